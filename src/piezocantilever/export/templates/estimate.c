/* The estimator's missing-sample rule (kernels.filters.step, docs/theory.md
   section 14.3), written once for the step: a missing (NaN) base sample
   holds the last estimate and leaves the state untouched; a missing voltage
   $ON_VOLTAGE; else the filter runs.
   *how: 0 ran, 1 held, 2 predicted. */
static $real ${P}estimate(${P}state *s, $real v,
    $real b, $real last, int *how)
{
    if (!isfinite(b)$HOLD_ON_VOLTAGE) {
        *how = 1;
        return last;
    }
$PREDICT    *how = 0;
    return $RUN;
}

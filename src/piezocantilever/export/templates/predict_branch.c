    if (!isfinite(v)) {
        /* the Kalman prediction step, no measurement update */
        *how = 2;
        return ${P}predict(s, b);
    }
$END_PREDICTION
/* One explicit-Euler step of a variable-structure observer
   (kernels.observers.vso_step, docs/theory.md section 7): returns the
   derivative estimate p + k0 (q - q_hat) of the state before the update. */
static $real ${P}vso($real *q_hat, $real *p, $real q, $real k0, $real k1, $real k2)
{
    const $real e = q - *q_hat;
    const $real sg = ${P}sign(e);
    const $real d = *p + k0 * e;
    *q_hat = *q_hat + ${P}DT * d;
    *p = *p + ${P}DT * (k1 * sg + k2 * e);
    return d;
}

/* The Kalman prediction step, dense. */
static $real ${P}predict(${P}state *s, $real b)
{
    return ${P}predict_rest(s->x, $ZERO, b);
}

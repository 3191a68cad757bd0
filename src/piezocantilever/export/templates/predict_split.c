/* The Kalman prediction step with its random-walk pole as an exact integrator
   z (docs/theory.md section 14.7): from the first missing voltage on, the
   state is x_r + PV z, z = PW x; z keeps its pole exactly 1 in any precision.
   Returns the force of the state before the update, then updates it. */
static $real ${P}predict(${P}state *s, $real b)
{
    $real y;
    int i;
    if (!s->in_prediction) {
        $real z = $ZERO;
        for (i = 0; i < $NX; ++i) {
            z += ${P}PW[i] * s->x[i];
        }
        for (i = 0; i < $NX; ++i) {
            s->x[i] -= ${P}PV[i] * z;
        }
        s->z = z;
        s->in_prediction = 1;
    }
    y = ${P}predict_rest(s->x, $ZERO, b) + ${P}PCV * s->z;
$Z_UPDATE    return y;
}

/* The end of a prediction: the state is x_r + PV z again. */
static void ${P}end_prediction(${P}state *s)
{
    int i;
    for (i = 0; i < $NX; ++i) {
        s->x[i] += ${P}PV[i] * s->z;
    }
    s->z = $ZERO;
    s->in_prediction = 0;
}

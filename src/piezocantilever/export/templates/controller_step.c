$PROTO
{
    $real vm = voltage_v;
    $real am = stage_position_m;
    $real sb, fh, a_d, ferr, u, u_prev;
$DECL_FF    int how, clamp, sat_prev;
    /* sensor samples: a missing one (NaN) reaches the estimator as missing
       (kernels.filters.step); a missing position is held for the base input */
    s->v_missing = !isfinite(vm);
    if (!isfinite(am)) {
        am = s->a_hold;
        s->a_missing = 1;
    } else {
        s->a_hold = am;
        s->a_missing = 0;
    }
    /* force estimate from V_o and the base position S = -(a - a(0)) */
    sb = -(am - s->base_ref);
    fh = ${P}estimate(s, vm, s->a_missing ? ($real)NAN : sb, s->f_hat, &how);
    s->f_hat = fh;
    /* safe state (docs/theory.md section 14.3): a missing position or a
       non-finite demand holds the command; nothing integrates, the observers
       wait (kernels.controller.controller_period) */
    s->safe_hold = s->a_missing || !isfinite(desired_force_n)
        || !isfinite(desired_force_rate_n_per_s) || !isfinite(desired_force_accel_n_per_s2);
    if (s->safe_hold) {
        s->frozen = 0;
        s->clipped = 0;
        *stage_command_v = s->u;
        return fh;
    }
    /* desired advance (paper Fig. 4, docs/theory.md section 8), clamped to the travel */
    a_d = s->surface + desired_force_n / ${P}K_ASSUMED + fh / ${P}K_C + s->z_int;
    clamp = 0;
    if (a_d > ${P}TRAVEL_HI) {
        a_d = ${P}TRAVEL_HI;
        clamp = 1;
    } else if (a_d < ${P}TRAVEL_LO) {
        a_d = ${P}TRAVEL_LO;
        clamp = 1;
    }
$FEEDFORWARD    /* outer integral of the force error, frozen while the command is clamped or
       the stage is far from a_d (anti-windup) */
    ferr = desired_force_n - fh;
    sat_prev = (s->u >= ${P}U_HI && ferr > $ZERO) || (s->u <= ${P}U_LO && ferr < $ZERO);
    if (clamp || sat_prev || $FABS(am - a_d) > ${P}TOL_TRACK) {
        s->frozen = 1;
    } else {
        s->frozen = 0;
        s->z_int += ${P}DT * ${P}OMEGA_I * ferr / ${P}K_ASSUMED;
    }
$LAW    /* amplifier range */
    s->clipped = 0;
    if (u > ${P}U_HI) {
        u = ${P}U_HI;
        s->clipped = 1;
    } else if (u < ${P}U_LO) {
        u = ${P}U_LO;
        s->clipped = 1;
    }
    if (!isfinite(u)) {
        u = u_prev;
    }
    s->u = u;
    s->a_d = a_d;
$ESTIMATES    *stage_command_v = u;
    return fh;
}

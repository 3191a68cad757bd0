    /* variable-structure observers on the measured advance: a -> a' -> a'' */
    vel = ${P}vso(&s->pos_hat, &s->pos_p, am, ${P}K0_POS, ${P}K1_POS, ${P}K2_POS);
    accel = ${P}vso(&s->vel_hat, &s->vel_p, vel, ${P}K0_VEL, ${P}K1_VEL, ${P}K2_VEL);
    u_prev = s->u;
    {
        /* MRC-PE: sliding variable s = e' + lambda e, perturbation estimate psi_hat,
           u = (a_d'' - f_n - psi_hat - lambda e' - K sat(s / Phi)) / b_hat */
        const $real e = am - a_d;
        const $real ed = vel - a_d1;
        const $real sv = ed + ${P}SLOPE * e;
        const $real fn = -${P}DAMP * vel - ${P}OMEGA_SQ * am;
        const $real psi = accel - fn - ${P}B_HAT * u_prev;
        $real sat = sv / ${P}BOUNDARY;
        if (sat > $ONE) {
            sat = $ONE;
        } else if (sat < -$ONE) {
            sat = -$ONE;
        }
        u = (a_d2 - fn - psi - ${P}SLOPE * ed - ${P}GAIN * sat) / ${P}B_HAT;
    }

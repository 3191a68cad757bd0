    u_prev = s->u;
    {
        /* PI with conditional integration: no integration into a clipped command */
        const $real e = a_d - am;
        const $real ui = s->integ + ${P}DT * ${P}KI * e;
        u = ${P}KP * e + ui;
        if (!((u > ${P}U_HI && e > $ZERO) || (u < ${P}U_LO && e < $ZERO))) {
            s->integ = ui;
        }
    }

    s->v_hat += ${P}PDT * dv;
    s->v_p += ${P}PDT * (${P}K1V * sg + ${P}K2V * e);
    {
        $real ds;
        e = b - s->s_hat;
        sg = ${P}sign(e);
        ds = s->s_p + ${P}K0A * e;
        s->s_hat += ${P}PDT * ds;
        s->s_p += ${P}PDT * (${P}K1A * sg + ${P}K2A * e);
        e = ds - s->r_hat;
        sg = ${P}sign(e);
        acc = s->r_p + ${P}K0B * e;
        s->r_hat += ${P}PDT * acc;
        s->r_p += ${P}PDT * (${P}K1B * sg + ${P}K2B * e);
    }

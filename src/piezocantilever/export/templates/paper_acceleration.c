    s->v_hat += ${P}PDT * dv;
    s->v_p += ${P}PDT * (${P}K1V * sg + ${P}K2V * e);
    acc = b;

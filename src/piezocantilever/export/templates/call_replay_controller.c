    ${R} u = 0;
    y[0] = (double)${name}_step(s, a[0], a[1], a[2], a[3], a[4], &u);
    y[1] = (double)u;

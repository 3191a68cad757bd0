    y[0] = (double)${name}_step(s, a[0], a[1]);

            out[0] = (double)${name}_step(&s, (${R})in[0], (${R})in[1]);

            {
                ${R} u = 0;
                out[0] = (double)${name}_step(&s, (${R})in[0], (${R})in[1], (${R})in[2], (${R})in[3],
                                             (${R})in[4], &u);
                out[1] = (double)u;
            }

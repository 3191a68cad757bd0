 *     ${name}_state s;
 *     ${name}_init(&s);
 *     each sample: f = ${name}_step(&s, voltage_v, base);

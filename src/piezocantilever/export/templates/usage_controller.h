 *     ${name}_state s;
 *     ${name}_init(&s);
 *     each period: f = ${name}_step(&s, voltage_v, stage_position_m,
 *                      fd, fd_rate, fd_accel, &u);  then apply u
 *     ${name}_reset(&s, position) restarts at a measured contact position [m].

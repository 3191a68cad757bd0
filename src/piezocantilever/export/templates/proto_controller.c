${real} ${P}step(${P}state *s, ${real} voltage_v, ${real} stage_position_m,
    ${real} desired_force_n, ${real} desired_force_rate_n_per_s,
    ${real} desired_force_accel_n_per_s2, ${real} *stage_command_v)

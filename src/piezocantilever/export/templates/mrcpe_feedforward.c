    a_d1 = desired_force_rate_n_per_s * ${P}COMP;
    a_d2 = desired_force_accel_n_per_s2 * ${P}COMP;

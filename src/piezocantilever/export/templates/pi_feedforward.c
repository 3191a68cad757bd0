    (void)desired_force_rate_n_per_s;   /* the PI has no feed-forward */
    (void)desired_force_accel_n_per_s2;

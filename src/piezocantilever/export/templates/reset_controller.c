    s->a_hold = stage_position_m;
    s->base_ref = stage_position_m;
    s->surface = stage_position_m;
    s->u = stage_position_m / ${P}STAGE_GAIN;
    s->${FIRST};
    s->a_d = stage_position_m;

$PROTO
{
    int how;
    s->last = ${P}estimate(s, voltage_v, $BASE, s->last, &how);
    s->held = how == 1;
$PREDICTED    return s->last;
}

$RESET_PROTO
{
    int i;
    for (i = 0; i < $NX; ++i) {
        s->x[i] = $ZERO;
    }
$SETS
}

$INIT_PROTO
{
    $START
}

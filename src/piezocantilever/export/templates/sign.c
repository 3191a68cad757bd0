/* sgn(e) as the observers use it: +1, -1, or 0 at e == 0. */
static $real ${P}sign($real e)
{
    return e > $ZERO ? $ONE : (e < $ZERO ? -$ONE : $ZERO);
}

/* $DOC */
static $real ${P}$FNAME($real x[$NX],
    $real u0, $real u1)
{
$UNUSED    $real xn[$NX];
$BODY
    return y;
}

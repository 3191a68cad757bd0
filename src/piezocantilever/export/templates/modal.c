/* One step of the real modal (tridiagonal) recursion
   (kernels.filters.modal_step): returns the force C x + D u of the state
   before the update; state r then
   takes TRI[r] . [old x_(r-1), old x_r, x_(r+1), V, base]. */
static $real ${P}modal($real x[$NX],
    $real u0, $real u1)
{
$BODY
    return y;
}

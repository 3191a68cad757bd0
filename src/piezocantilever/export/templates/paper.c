/* The paper path (kernels.observers.paper_run): variable-structure observer of
   V_o' (paper eqs. 21-25), $BASE_DOC, the complementary filter
   V_c = (V_c + dt V_o' + eps dt V_o) / (1 + eps dt), and the stabilised inverse
   driven by V_c and S'' (docs/theory.md sections 6-7). */
static $real ${P}paper(${P}state *s, $real v, $real b)
{
    $real e = v - s->v_hat;
    $real sg = ${P}sign(e);
    const $real dv = s->v_p + ${P}K0V * e;
    $real acc;
$BASE_CODE
    s->v_c = (s->v_c + ${P}PDT * dv + ${P}EPS_DT * v) / ${P}DENOM;
    return ${P}filter(s->x, s->v_c, acc);
}

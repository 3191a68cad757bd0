/* $ABOUT
 */
#include "${NAME}.h"

#include <math.h>

#if defined(__FAST_MATH__)
#error "${NAME}.c: compile without -ffast-math"
#endif

#if defined(__clang__)
#pragma STDC FP_CONTRACT OFF
#endif

$TABLES
$CODE

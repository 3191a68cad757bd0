/* $ABOUT
 *
 * Usage (no dynamic memory, no global state: all of it lives in the struct):
$USAGE *
 * Step inputs, sampled at t_k every $DT_TEXT s:
$DOC_INPUTS
 * Step outputs:
$DOC_OUTPUTS
 *
 * Compile as C99 without -ffast-math and without floating-point contraction
 * (gcc: -std=c99, or -ffp-contract=off in a GNU mode) for round-off agreement
 * with the Python $WHAT. Under -ffast-math the compiler may reassociate the
 * sums and drop the NaN tests of the missing-sample rule: it is refused.
 */
#ifndef ${U}H
#define ${U}H

#if defined(__FAST_MATH__)
#error "$NAME: compile without -ffast-math (it reorders the sums and removes the NaN tests of the missing-sample rule)"
#endif

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* the arithmetic type of the port: $PRECISION precision */
typedef $CTYPE $real;

#define ${U}N_STATES $N_STATES /* states of the estimator's filter */
#define ${U}SAMPLE_TIME_S $DT_LITERAL /* sample time [s] */

typedef struct ${NAME}_state {
$MEMBERS
} ${NAME}_state;

/* Start from the design's initial state. */
$INIT_PROTO;
/* Start again$RESET_DOC. */
$RESET_PROTO;
/* One sample; returns the force estimate [N]$STEP_DOC. */
$STEP_PROTO;

#ifdef __cplusplus
}
#endif

#endif /* ${U}H */

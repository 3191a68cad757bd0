/* The verifier's replay program (a host tool, not part of the port).
 *
 *     replay IN.bin N OUT.bin BATCHES STEPS
 *
 * prints "state_size S", replays the N rows of IN.bin (N_IN doubles each,
 * native byte order) from ${name}_init, writes N_OUT doubles per row to
 * OUT.bin, then times BATCHES batches of STEPS calls of the step, cycling over
 * the rows (the state restarts at each cycle, as in the replay), and prints
 * "ns T" (nanoseconds per step) for each batch. It runs as a child process
 * of the verifier, which stops it after its time limit.
 */
#define _POSIX_C_SOURCE 199309L
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "${name}.h"

#define N_IN ${n_in}
#define N_OUT ${n_out}

static void step(${name}_state *s, const ${name}_real *a, double *y)
{
${call}
}

int main(int argc, char **argv)
{
    long n, k, batches, steps, b, row;
    double *in, *out, acc = 0.0;
    ${name}_real xin[N_IN];
    ${name}_state s;
    FILE *f;
    int j;
    if (argc != 6) {
        fprintf(stderr, "replay: IN.bin N OUT.bin BATCHES STEPS\n");
        return 2;
    }
    n = strtol(argv[2], NULL, 10);
    batches = strtol(argv[4], NULL, 10);
    steps = strtol(argv[5], NULL, 10);
    if (n < 1 || batches < 0 || steps < 1) {
        fprintf(stderr, "replay: bad counts\n");
        return 2;
    }
    in = malloc((size_t)n * N_IN * sizeof(double));
    out = malloc((size_t)n * N_OUT * sizeof(double));
    if (in == NULL || out == NULL) {
        fprintf(stderr, "replay: out of memory\n");
        return 2;
    }
    f = fopen(argv[1], "rb");
    if (f == NULL || fread(in, sizeof(double), (size_t)n * N_IN, f) != (size_t)n * N_IN) {
        fprintf(stderr, "replay: cannot read %s\n", argv[1]);
        return 2;
    }
    fclose(f);
    printf("state_size %lu\n", (unsigned long)sizeof(${name}_state));
    fflush(stdout);
    ${name}_init(&s);
    for (k = 0; k < n; ++k) {
        for (j = 0; j < N_IN; ++j) {
            xin[j] = (${name}_real)in[k * N_IN + j];
        }
        step(&s, xin, out + k * N_OUT);
    }
    f = fopen(argv[3], "wb");
    if (f == NULL || fwrite(out, sizeof(double), (size_t)n * N_OUT, f) != (size_t)n * N_OUT
        || fclose(f) != 0) {
        fprintf(stderr, "replay: cannot write %s\n", argv[3]);
        return 2;
    }
    for (b = 0; b < batches; ++b) {
        struct timespec t0, t1;
        double y[N_OUT];
        row = 0;
        ${name}_init(&s);
        clock_gettime(CLOCK_MONOTONIC, &t0);
        for (k = 0; k < steps; ++k) {
            if (row == n) {
                row = 0;
                ${name}_init(&s);
            }
            for (j = 0; j < N_IN; ++j) {
                xin[j] = (${name}_real)in[row * N_IN + j];
            }
            step(&s, xin, y);
            acc += y[0];
            ++row;
        }
        clock_gettime(CLOCK_MONOTONIC, &t1);
        printf("ns %.17g\n", ((double)(t1.tv_sec - t0.tv_sec) * 1e9
                              + (double)(t1.tv_nsec - t0.tv_nsec)) / (double)steps);
    }
    printf("sink %.17g\n", acc);
    free(in);
    free(out);
    return 0;
}

/* check.c: replay test_vectors.csv through ${name}_step and print the largest error.
 *
 * A host tool (stdio, stdlib), not part of the real-time port. Build and run:
 *     cc -std=c99 -O2 check.c ${name}.c -lm -o check && ./check test_vectors.csv
 * Optional second argument: the tolerance on the largest error relative to each
 * output's full scale (default ${tol}); the exit status is 0 within it, 1 beyond.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "${name}.h"

#define MAX_LINE 8192
#define MAX_COLS 64
#define N_IN ${n_in}
#define N_OUT ${n_out}

static const char *const in_names[N_IN] = {${in_names}};
static const char *const out_names[N_OUT] = {${out_names}};

/* split a CSV line in place; returns the number of cells */
static int split(char *line, char **cells)
{
    int n = 0;
    char *p = line;
    char *end = line + strlen(line);
    while (end > line && (end[-1] == '\n' || end[-1] == '\r')) {
        *--end = '\0';
    }
    cells[n++] = p;
    for (; *p != '\0'; ++p) {
        if (*p == ',') {
            *p = '\0';
            if (n < MAX_COLS) {
                cells[n++] = p + 1;
            }
        }
    }
    return n;
}

static int find(char **cells, int n, const char *name)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (strcmp(cells[i], name) == 0) {
            return i;
        }
    }
    fprintf(stderr, "check: column %s is missing\n", name);
    exit(2);
}

int main(int argc, char **argv)
{
    const char *path = argc > 1 ? argv[1] : "test_vectors.csv";
    const double tol = argc > 2 ? strtod(argv[2], NULL) : ${tol};
    char line[MAX_LINE];
    char *cells[MAX_COLS];
    int in_col[N_IN], out_col[N_OUT];
    double scale[N_OUT], max_abs[N_OUT], worst = 0.0;
    long rows = 0;
    int pass, i, n;
    ${name}_state s;
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fprintf(stderr, "check: cannot open %s\n", path);
        return 2;
    }
    if (fgets(line, sizeof line, f) == NULL) {
        fprintf(stderr, "check: %s is empty\n", path);
        return 2;
    }
    n = split(line, cells);
    for (i = 0; i < N_IN; ++i) {
        in_col[i] = find(cells, n, in_names[i]);
    }
    for (i = 0; i < N_OUT; ++i) {
        out_col[i] = find(cells, n, out_names[i]);
        scale[i] = 0.0;
        max_abs[i] = 0.0;
    }
    /* pass 0: full scale of each output; pass 1: replay */
    for (pass = 0; pass < 2; ++pass) {
        ${name}_init(&s);
        rewind(f);
        if (fgets(line, sizeof line, f) == NULL) {
            return 2;
        }
        while (fgets(line, sizeof line, f) != NULL) {
            double in[N_IN], ref[N_OUT], out[N_OUT];
            if (split(line, cells) < n) {
                continue;
            }
            for (i = 0; i < N_IN; ++i) {
                in[i] = strtod(cells[in_col[i]], NULL);
            }
            for (i = 0; i < N_OUT; ++i) {
                ref[i] = strtod(cells[out_col[i]], NULL);
            }
            if (pass == 0) {
                for (i = 0; i < N_OUT; ++i) {
                    if (fabs(ref[i]) > scale[i]) {
                        scale[i] = fabs(ref[i]);
                    }
                }
                ++rows;
                continue;
            }
${call}
            for (i = 0; i < N_OUT; ++i) {
                const double err = fabs(out[i] - ref[i]);
                if (!(err <= max_abs[i])) {
                    max_abs[i] = err;
                }
            }
        }
    }
    fclose(f);
    printf("%s: %ld samples, %s precision\n", path, rows, sizeof(${name}_real) == sizeof(float)
           ? "single" : "double");
    for (i = 0; i < N_OUT; ++i) {
        const double rel = scale[i] > 0.0 ? max_abs[i] / scale[i] : max_abs[i];
        printf("%s: max abs error %.6e, full scale %.6e, relative %.6e\n", out_names[i],
               max_abs[i], scale[i], rel);
        if (!(rel <= worst)) {
            worst = rel;
        }
    }
    printf("max relative error %.6e (tolerance %.1e): %s\n", worst, tol,
           worst <= tol ? "PASS" : "FAIL");
    return worst <= tol ? 0 : 1;
}

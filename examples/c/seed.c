/* Evaluates the seed model through its generated C header and source, at
 * the model's initial state and default parameters; src/bin/seed.rs prints
 * the same numbers through the generated Rust. */
#include <stdio.h>

#include "sphere_muscle.h"

int main(void)
{
    /* Defaults, in the order the header lists. */
    const double p[SPHERE_MUSCLE_NP] = {1.0, 1.0, 20.0, 3.0, 2.0, 0.5, 1.0, -1.5, 1.5, -1.0};
    const double x[SPHERE_MUSCLE_NX] = {1.2, 0.4, 0.5, -0.8};
    double c[SPHERE_MUSCLE_NC];
    double xdot[SPHERE_MUSCLE_NX];
    double y[SPHERE_MUSCLE_NY];
    int i;

    if (sphere_muscle_abi_version() != SPHERE_MUSCLE_ABI_VERSION) {
        fprintf(stderr, "ABI mismatch\n");
        return 1;
    }
    sphere_muscle_prepare(p, c);
    if (sphere_muscle_rhs(0.0, x, NULL, c, xdot) != SPHERE_MUSCLE_OK || sphere_muscle_outputs(x, NULL, c, y) != SPHERE_MUSCLE_OK) {
        fprintf(stderr, "evaluation failed\n");
        return 1;
    }
    printf("xdot");
    for (i = 0; i < SPHERE_MUSCLE_NX; ++i) {
        printf(" %.17e", xdot[i]);
    }
    printf("\n");
    double e;
    if (sphere_muscle_energy(x, c, &e) != 0) {
        return 1;
    }
    printf("energy %.17e\n", e);
    printf("L_tot %.17e\n", y[SPHERE_MUSCLE_Y_L_tot]);
    return 0;
}

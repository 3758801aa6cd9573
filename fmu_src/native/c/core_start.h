/* The core's start: the constants derived from the parameters (constants.c) and the start
 * state of docs/model.md §4 (equilibrium.c), beside the stepping core of core.h. */
#ifndef CROSSGEAR_CORE_START_H
#define CROSSGEAR_CORE_START_H

#include <stddef.h>

#include "core.h"

/* C (N_C) from P; 0 with the rule a parameter set breaks in why (constants.py's words) */
int derive_constants(const double *P, double *C, char *why, size_t size);

/* y (N_Y) and the contact modes of start_state 0 / 1 / 2; 0: no equilibrium (a gear held by
 * no mesh), or the rotation mode's start phases do not converge */
int static_state(const double *C, const double *U, double w_in_start, double *y,
                 int64_t *modes);
int quasi_static_state(const double *C, const double *U, double w_in_start, double f_mesh,
                       double *y, int64_t *modes);
void given_state(const double *C, const double *P, double f_mesh, double *y, int64_t *modes,
                 double *phase);
/* the sensitivities at the start: the columns of dy(0)/dx(0), the f_mesh one 0 */
void start_sensitivities(double *S, const double *C, const double *U);

#endif

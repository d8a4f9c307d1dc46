/* The number of coordinates and the array accessor of the n-DOF models. The generated
 * config.h defines N_DOF (and instance.h VA) once the shared layer knows arrays; until then
 * a component is one coordinate and VA(name) is the address of its one slot. */
#ifndef PSMC_DOF_H
#define PSMC_DOF_H

#include "instance.h"

#ifndef N_DOF
#define N_DOF 1
#endif

/* A double * to the first element of the array variable `name` (row-major for matrices). */
#ifndef VA
#define VA(name) (&inst->v[VR_##name])
#endif

#endif

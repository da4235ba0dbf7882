/* State layout of the chamber unit chamber_mean.c, the paper's model (docs/model.md 8, 9): one
 * pneumatic state per leg, the differential pressure p_d, with the mean pressure p_m held fixed.
 * physics.h includes this header from the unit's directory (CMake's include path picks the unit),
 * so the state count is a compile-time constant of each FMU. */
#ifndef SP_CHAMBER_LAYOUT_H
#define SP_CHAMBER_LAYOUT_H

#define SP_NPNEU 1                             /* pneumatic states per leg, first in the leg */
#define SP_PNEU_NAMES "p_d"                    /* their names (leg[i].<name>) */
enum { SP_K_P_D = 0 };
#define SP_CHAMBER_FIXED_MEAN 1                /* p_p + p_n = 2 p_m at all times */
#define SP_FMUSTATE_MAGIC 0x53504653u          /* "SPFS": serialized FMU states of this model */

#endif

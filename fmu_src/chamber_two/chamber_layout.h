/* State layout of the chamber unit chamber_two.c (docs/model.md 8.5): both chamber pressures per
 * leg as states, p_p then p_n, each integrated by its own energy balance (eqs. 53-54). physics.h
 * includes this header from the unit's directory (CMake's include path picks the unit). */
#ifndef SP_CHAMBER_LAYOUT_H
#define SP_CHAMBER_LAYOUT_H

#define SP_NPNEU 2                             /* pneumatic states per leg, first in the leg */
#define SP_PNEU_NAMES "p_p", "p_n"             /* their names (leg[i].<name>) */
enum { SP_K_P_P = 0, SP_K_P_N = 1 };
#define SP_CHAMBER_FIXED_MEAN 0                /* the mean pressure is free */
#define SP_FMUSTATE_MAGIC 0x53324653u          /* "S2FS": serialized FMU states of this model */

#endif

/* Measurement points (DOFs) shared by campaigns, FRF sets and mode sets. */
#ifndef EMA_POINTS_H
#define EMA_POINTS_H

#include "ema/status.h"

/* Direction codes follow UFF: the point's own frame, radial = +1, tangential = +2, axial = +3;
 * a negative code is the opposite sense; 0 is a scalar point. */
enum { EMA_DIR_SCALAR = 0, EMA_DIR_RADIAL = 1, EMA_DIR_TANGENTIAL = 2, EMA_DIR_AXIAL = 3 };

/* One measurement point of a structure. Plain data. */
typedef struct ema_point {
    int node;            /* node number, >= 1, unique within a set */
    char label[32];      /* free label, for example "T01" or "D" */
    char part[16];       /* "tread", "sidewall", "rim" or any other name; "" if unknown */
    double angle_deg;    /* circumferential angle, degrees; NaN if unknown */
    int direction;       /* EMA_DIR_* code (may be negative) */
} ema_point;

/* Direction code for a name ("radial", "tangential", "axial", "+x", "-z", "scalar"...);
 * returns 0 on success, -1 if the name is unknown. */
EMA_API int ema_direction_parse(const char *name, int *code);

/* Name of a direction code: "radial", "tangential", "axial", "-radial", ... or "scalar". */
EMA_API const char *ema_direction_name(int code);

#endif

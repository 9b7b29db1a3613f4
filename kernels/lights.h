// The incident light at a point from each kind of light, read from the packed light table
// (layout: pyhost/phongcast/shading.py, LIGHT_*).
#ifndef PHONGCAST_LIGHTS_H
#define PHONGCAST_LIGHTS_H

#include "real.h"

#define LIGHT_FIELDS 16
#define L_POSITION 0
#define L_DIRECTION 3
#define L_COLOR 6
#define L_SPECULAR 9
#define L_INTENSITY 12
#define L_INV_RANGE 13
#define L_COS_OUTER 14
#define L_INV_CONE_WIDTH 15
#define DISTANCE_FLOOR R(1e-4)

typedef struct {
    real3 l;    // unit vector towards the light (0 when the light sits on the point)
    real att;   // intensity x falloff x cone
    real3 s_d;  // diffuse colour of the light
    real3 s_s;  // specular colour of the light
} IncidentLight;

// w(d) = clamp(1 - (d/range)^4, 0, 1)^2: smooth, 0 at the range; 1 without a range
// (inv_range = 0).
inline real distance_window(real d, real inv_range) {
    real x = d * inv_range;
    real x2 = x * x;
    real w = clamp(R(1) - x2 * x2, R(0), R(1));
    return w * w;
}

// 1 / d^2 with d already floored at DISTANCE_FLOOR.
inline real inverse_square(real d) {
    return R(1) / (d * d);
}

// clamp((cd - cos(outer)) / max(cos(inner) - cos(outer), 1e-4), 0, 1)^2; the host passes
// the reciprocal of the floored width.
inline real spot_cone(real cd, real cos_outer, real inv_width) {
    real c = clamp((cd - cos_outer) * inv_width, R(0), R(1));
    return c * c;
}

inline IncidentLight light_colors(__constant const real *row, real att) {
    IncidentLight in;
    in.att = att;
    in.s_d = load_real3(row, L_COLOR);
    in.s_s = load_real3(row, L_SPECULAR);
    return in;
}

inline IncidentLight directional_light(__constant const real *row) {
    IncidentLight in = light_colors(row, row[L_INTENSITY]);
    in.l = -load_real3(row, L_DIRECTION);  // the host stores a unit travel direction
    return in;
}

inline IncidentLight point_light(__constant const real *row, real3 p) {
    real3 L = load_real3(row, L_POSITION) - p;
    real d = fmax(length(L), DISTANCE_FLOOR);
    IncidentLight in = light_colors(
        row, row[L_INTENSITY] * distance_window(d, row[L_INV_RANGE]) * inverse_square(d));
    in.l = L / d;
    return in;
}

inline IncidentLight spot_light(__constant const real *row, real3 p) {
    IncidentLight in = point_light(row, p);
    real cd = dot(load_real3(row, L_DIRECTION), -in.l);
    in.att *= spot_cone(cd, row[L_COS_OUTER], row[L_INV_CONE_WIDTH]);
    return in;
}

#endif

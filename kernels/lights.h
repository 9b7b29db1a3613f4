// The light arriving at a point from each kind of light, read from the packed light table
// (one row of LIGHT_FIELDS reals per light; layout in pyhost/phongcast/tables.py). Every
// kind's function takes the row and the points, so that the kernel can walk the kinds alike.
#ifndef PHONGCAST_LIGHTS_H
#define PHONGCAST_LIGHTS_H

#include "tables.h"
#include "wide.h"

typedef struct {
    vec3 l;     // unit vector towards the light (0 where the light sits on the point)
    realv att;  // intensity x falloff x cone
    realv n_dot_l;  // n.l at the surface, set by lights_at.h
#if PC_WIDE_SPECULAR
    __constant const real *row;  // the light's row, for l in float64 (phong.h)
    bool positional;             // a point or spot light: l from its position
#endif
    vec3 s_d;   // the light's diffuse colour
    vec3 s_s;   // the light's specular colour
} IncidentLight;

// w(d) = clamp(1 - (d/range)^4, 0, 1)^2: smooth, 0 from the range on; 1 without a range
// (the host stores inv_range = 0).
PC_INLINE realv distance_window(realv d, real inv_range) {
    realv x = d * inv_range;
    realv x2 = x * x;
    realv w = at_least(R(1) - x2 * x2, R(0));  // x >= 0, so 1 - x^4 <= 1
    return w * w;
}

// 1 / d^2, d already floored at DISTANCE_FLOOR.
PC_INLINE realv inverse_square(realv d) {
    return R(1) / (d * d);
}

// clamp((cd - cos(outer)) / max(cos(inner) - cos(outer), 1e-4), 0, 1)^2; the host stores the
// reciprocal of the floored width.
PC_INLINE realv spot_cone(realv cd, real cos_outer, real inv_width) {
    realv c = at_most(at_least((cd - cos_outer) * inv_width, R(0)), R(1));
    return c * c;
}

PC_INLINE IncidentLight light_colors(__constant const real *row) {
    IncidentLight in;
    in.s_d = row_vec3(row, L_COLOR);
    in.s_s = row_vec3(row, L_SPECULAR);
#if PC_WIDE_SPECULAR
    in.row = row;
    in.positional = false;
#endif
    return in;
}

PC_INLINE IncidentLight directional_light(__constant const real *row, vec3 p) {
    IncidentLight in = light_colors(row);
    in.l = v3_neg(row_vec3(row, L_DIRECTION));  // the host stores the unit travel direction
    in.att = (realv)(row[L_INTENSITY]);
    return in;
}

// d = max(|L - p|, DISTANCE_FLOOR), from the offset L - p to the light.
PC_INLINE realv light_distance(vec3 to_light) {
    return at_least(sqrt_lanes(v3_dot(to_light, to_light)), R(DISTANCE_FLOOR));
}

// A point light's colours and attenuation, given l and d.
PC_INLINE IncidentLight point_light_from(__constant const real *row, vec3 l, realv d) {
    IncidentLight in = light_colors(row);
    in.l = l;
    in.att = row[L_INTENSITY] * distance_window(d, row[L_INV_RANGE]) * inverse_square(d);
#if PC_WIDE_SPECULAR
    in.positional = true;
#endif
    return in;
}

// l = (L - p) / d towards a point or spot light, and d: the one statement of both, which the
// blind-spot test's copy of the block's code (lights_at.h) shares bit for bit.
PC_INLINE vec3 point_direction(__constant const real *row, vec3 p, realv *d) {
    vec3 to_light = v3_sub(row_vec3(row, L_POSITION), p);
    *d = light_distance(to_light);
    return v3_scale(to_light, R(1) / *d);
}

PC_INLINE IncidentLight point_light(__constant const real *row, vec3 p) {
    realv d;
    vec3 l = point_direction(row, p, &d);
    return point_light_from(row, l, d);
}

// A point light's incident light times the spot cone around the row's direction.
PC_INLINE IncidentLight with_cone(__constant const real *row, IncidentLight in) {
    realv cd = v3_dot(row_vec3(row, L_DIRECTION), v3_neg(in.l));
    in.att *= spot_cone(cd, row[L_COS_OUTER], row[L_INV_CONE_WIDTH]);
    return in;
}

PC_INLINE IncidentLight spot_light(__constant const real *row, vec3 p) {
    return with_cone(row, point_light(row, p));
}

#endif

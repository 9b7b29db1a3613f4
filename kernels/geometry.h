// The surface at a hit: position from barycentrics, interpolated normal, two-sided flip.
#ifndef PHONGCAST_GEOMETRY_H
#define PHONGCAST_GEOMETRY_H

#include "vec3.h"

typedef struct {
    vec3 p;  // position, camera-relative (the eye is the origin)
    vec3 n;  // unit shading normal, on the viewer's side
    vec3 v;  // unit vector to the viewer
} Surface;

// p = (1 - u - v) p0 + u p1 + v p2 (Embree's convention).
PC_INLINE vec3 position_from_barycentrics(vec3 p0, vec3 p1, vec3 p2, realv u, realv v) {
    return v3_add(v3_add(v3_scale(p0, R(1) - u - v), v3_scale(p1, u)), v3_scale(p2, v));
}

// The vertex normals blended with the same weights and normalized; where they cancel (a
// zero sum), the geometric normal ng stands in, normalized only in a block that needs it.
PC_INLINE vec3 interpolate_normal(vec3 n0, vec3 n1, vec3 n2, realv u, realv v, vec3 ng) {
    vec3 n = position_from_barycentrics(n0, n1, n2, u, v);
    realv len2 = v3_dot(n, n);
    maskv cancelled = len2 <= R(0);
    if (any_lane(cancelled))
        n = v3_pick(cancelled, v3_safe_normalize(ng), n);
    return v3_scale(n, rsqrt_lanes(pick(cancelled, (realv)(R(1)), len2)));
}

// Two-sided lighting: where the viewer sees the back of the triangle (ng.v < 0), the normal
// is turned to face the viewer, so the back is lit as a front.
PC_INLINE vec3 face_forward(vec3 n, vec3 ng, vec3 view) {
    return v3_pick(v3_dot(ng, view) < R(0), v3_neg(n), n);
}

#endif

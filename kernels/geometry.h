// The surface at a hit: position from barycentrics, interpolated normal, two-sided flip.
#ifndef PHONGCAST_GEOMETRY_H
#define PHONGCAST_GEOMETRY_H

#include "real.h"

typedef struct {
    real3 p;  // position, camera-relative (the eye is the origin)
    real3 n;  // unit shading normal, facing the viewer's side
    real3 v;  // unit vector to the viewer
} Surface;

// x / |x|, and 0 for a zero vector instead of NaN.
inline real3 safe_normalize(real3 x) {
    real len2 = dot(x, x);
    return len2 > R(0) ? x * rsqrt(len2) : (real3)(R(0));
}

// p = (1 - u - v) p0 + u p1 + v p2 (Embree's convention).
inline real3 position_from_barycentrics(real3 p0, real3 p1, real3 p2, real u, real v) {
    return (R(1) - u - v) * p0 + u * p1 + v * p2;
}

// The vertex normals blended with the same weights, normalized; where they cancel (a zero
// sum), the geometric normal stands in.
inline real3 interpolate_normal(real3 n0, real3 n1, real3 n2, real u, real v, real3 ng_unit) {
    real3 n = (R(1) - u - v) * n0 + u * n1 + v * n2;
    real len2 = dot(n, n);
    return len2 > R(0) ? n * rsqrt(len2) : ng_unit;
}

// Two-sided lighting: a back face seen by the viewer is lit as its front.
inline real3 face_forward(real3 n, real3 ng, real3 v) {
    return dot(ng, v) < R(0) ? -n : n;
}

#endif

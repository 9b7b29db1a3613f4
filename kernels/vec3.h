// Three-vectors of VW lanes: x, y and z each a realv. The arithmetic the lighting needs,
// written once so that the formulas above it read as in the lecture.
#ifndef PHONGCAST_VEC3_H
#define PHONGCAST_VEC3_H

#include "real.h"

typedef struct {
    realv x, y, z;
} vec3;

PC_INLINE vec3 v3(realv x, realv y, realv z) {
    vec3 r = {x, y, z};
    return r;
}

PC_INLINE vec3 v3_uniform(real x, real y, real z) {  // the same vector in every lane
    return v3((realv)(x), (realv)(y), (realv)(z));
}

PC_INLINE vec3 v3_add(vec3 a, vec3 b) { return v3(a.x + b.x, a.y + b.y, a.z + b.z); }
PC_INLINE vec3 v3_sub(vec3 a, vec3 b) { return v3(a.x - b.x, a.y - b.y, a.z - b.z); }
PC_INLINE vec3 v3_mul(vec3 a, vec3 b) { return v3(a.x * b.x, a.y * b.y, a.z * b.z); }
PC_INLINE vec3 v3_scale(vec3 a, realv s) { return v3(a.x * s, a.y * s, a.z * s); }
PC_INLINE vec3 v3_neg(vec3 a) { return v3(-a.x, -a.y, -a.z); }
PC_INLINE realv v3_dot(vec3 a, vec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

PC_INLINE vec3 v3_cross(vec3 a, vec3 b) {
    return v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x);
}

// c ? a : b, lane by lane.
PC_INLINE vec3 v3_pick(maskv c, vec3 a, vec3 b) {
    return v3(pick(c, a.x, b.x), pick(c, a.y, b.y), pick(c, a.z, b.z));
}

// a / |a|, and 0 for a zero vector instead of NaN.
PC_INLINE vec3 v3_safe_normalize(vec3 a) {
    realv len2 = v3_dot(a, a);
    return v3_scale(a, pick(len2 > R(0), rsqrt_lanes(len2), (realv)(R(0))));
}

#endif

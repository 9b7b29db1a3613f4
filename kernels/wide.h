// float64 lanes beside the float32 ones, for the few computations of a float32 kernel that
// float32 cannot hold (docs/lighting.md, "precision auto"):
//   PC_BLIND_SPOT 1: a point or spot light closer to a point, or to its tangent plane, than
//                    the float32 position can resolve gets its light geometry (L - p, d, l,
//                    n.l) in float64, and a directional light near a surface's terminator
//                    its n.l, for the rows PC_BLIND_SPOT_ROW names (lights_at.h);
//   PC_LARGE_TRIANGLES 1: blocks on triangles whose corners are large against their
//                    distance from the eye rebuild p from its float64 blend (surface.h);
//   PC_NARROW_CONE 1: narrow spot cones are float64 in their penumbra (lights_at.h);
//   PC_WIDE_SPECULAR 1: blocks of a material whose shininess amplifies float32's rounding of
//                    r.v beyond the contract compute n, l, v and r.v in float64, and x^sh
//                    from that r.v (phong.h, power.h).
// Each is 0 unless the host asks (opencl.KernelConfig); the accurate kernel is float64
// throughout and needs neither.
#ifndef PHONGCAST_WIDE_H
#define PHONGCAST_WIDE_H

#include "vec3.h"

#ifndef PC_BLIND_SPOT
#define PC_BLIND_SPOT 0
#endif
#ifndef PC_LARGE_TRIANGLES
#define PC_LARGE_TRIANGLES 0
#endif
#ifndef PC_NARROW_CONE
#define PC_NARROW_CONE 0
#endif
#ifndef PC_POSITIONAL_BAND  // n.l's band for point and spot lights too (lights_at.h): auto
#define PC_POSITIONAL_BAND 0
#endif
#ifndef PC_WIDE_SPECULAR
#define PC_WIDE_SPECULAR 0
#endif
#ifndef PC_BLIND_SPOT_ROW  // the light-table rows whose test can fire (blind_spot.py): all
#define PC_BLIND_SPOT_ROW(i) 1
#endif
// the blocks whose triangles the host marks (blind_spot.py) run a second copy of the code
#define PC_TESTED (PC_BLIND_SPOT || PC_LARGE_TRIANGLES)
#define PC_WIDE (PC_TESTED || PC_NARROW_CONE || PC_WIDE_SPECULAR)
#if PHONG_ACCURATE && PC_WIDE
#error "the accurate kernel is float64 throughout: no PC_BLIND_SPOT, PC_LARGE_TRIANGLES, ..."
#endif

#if PC_WIDE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef PC_CAT(double, VW) widev;
typedef PC_CAT(long, VW) widemaskv;
#define convert_widev PC_CAT(convert_double, VW)
#define convert_intv PC_CAT(convert_int, VW)
#define as_widemaskv PC_CAT(as_long, VW)
#define as_widev PC_CAT(as_double, VW)

typedef struct {
    widev x, y, z;
} wvec3;

PC_INLINE wvec3 w3(widev x, widev y, widev z) {
    wvec3 r = {x, y, z};
    return r;
}

PC_INLINE wvec3 widen(vec3 a) {
    return w3(convert_widev(a.x), convert_widev(a.y), convert_widev(a.z));
}

PC_INLINE vec3 narrow(wvec3 a) {
    return v3(convert_realv(a.x), convert_realv(a.y), convert_realv(a.z));
}

PC_INLINE wvec3 w3_add(wvec3 a, wvec3 b) { return w3(a.x + b.x, a.y + b.y, a.z + b.z); }
PC_INLINE wvec3 w3_sub(wvec3 a, wvec3 b) { return w3(a.x - b.x, a.y - b.y, a.z - b.z); }
PC_INLINE wvec3 w3_scale(wvec3 a, widev s) { return w3(a.x * s, a.y * s, a.z * s); }
PC_INLINE widev w3_dot(wvec3 a, wvec3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }

PC_INLINE wvec3 w3_pick(widemaskv c, wvec3 a, wvec3 b) {
    return w3(c ? a.x : b.x, c ? a.y : b.y, c ? a.z : b.z);
}

// sqrt lane by lane: on double lanes faster than the vector call (real.h).
PC_INLINE widev wide_sqrt(widev x) {
    union { widev v; double s[VW]; } a = {x};
    for (int k = 0; k < VW; ++k)
        a.s[k] = __builtin_sqrt(a.s[k]);
    return a.v;
}

// 1 / sqrt(x) for x > 0, cheaper: float32's rsqrt, then one Newton step in float64,
// r (3 - x r^2) / 2, which squares the seed's relative error (a few u) to below 1e-13;
// float64's division and square root cost several times as much (measured). Lanes outside
// float32's normal range take float64's own. Not correctly rounded: a unit vector from it
// is off by up to 1e-13, and r.v = 1 exactly would not be 1 (at sh = 1e20, x^sh = 0).
PC_INLINE widev wide_rsqrt(widev x) {
    widemaskv in_range = (x > 1e-36) & (x < 1e36);
    widev r = convert_widev(rsqrt_lanes(convert_realv(in_range ? x : (widev)(1.0))));
    r = r * (1.5 - 0.5 * x * r * r);
    if (any_lane(convert_maskv(!in_range))) {
        union { widev v; double s[VW]; } a = {x}, b = {r};
        for (int k = 0; k < VW; ++k)
            if (!(a.s[k] > 1e-36 && a.s[k] < 1e36))
                b.s[k] = 1.0 / __builtin_sqrt(a.s[k]);
        r = b.v;
    }
    return r;
}

// a / |a|, 0 for a zero vector, correctly rounded as the reference's.
PC_INLINE wvec3 w3_safe_normalize(wvec3 a) {
    widev len2 = w3_dot(a, a);
    return w3_scale(a, len2 > 0.0 ? 1.0 / wide_sqrt(len2) : (widev)(0.0));
}

// A table's xyz with its float32 rounding error added back: the host stores x - (float)x
// at `lo` (opencl.py), so hi + lo is the float64 value (to float32's precision squared).
#define row_wide3(row, hi, lo)                                                   \
    w3((widev)((double)(row)[(hi)] + (double)(row)[(lo)]),                       \
       (widev)((double)(row)[(hi) + 1] + (double)(row)[(lo) + 1]),               \
       (widev)((double)(row)[(hi) + 2] + (double)(row)[(lo) + 2]))
#endif

#endif

// The surface at a hit, rebuilt from the mesh: each lane's triangle, the position from the
// barycentrics, the interpolated normal, the two-sided flip. Triangles are int4 records (three
// vertex indices, the material index), so one load per lane fetches both.
#ifndef PHONGCAST_SURFACE_H
#define PHONGCAST_SURFACE_H

#include "hits.h"
#include "tables.h"
#include "wide.h"

typedef struct {
    vec3 p;  // position, camera-relative (the eye is the origin)
    vec3 n;  // unit shading normal, on the viewer's side
    vec3 v;  // unit vector to the viewer
#if PC_BLIND_SPOT
    realv kappa;  // 1 / |N|, N the blend of the vertex normals (interpolate_normal)
#endif
} Surface;

// Where a block's float32 inputs are: the float64 paths (wide.h) read them again, in the few
// blocks that need them, rather than keep the corners in registers through the light loop
// (but for the blind-spot test's copy of a block's code, which keeps a block's corners when
// its lanes span several triangles: shade.cl).
typedef struct {
    __global const float *positions, *normals;
    __global const int4 *triangles;
    __global const int *hit_prim;
    __global const float *hit_u, *hit_v;
    int base, n;
} SurfaceSource;

// p = (1 - u - v) p0 + u p1 + v p2 (Embree's convention).
PC_INLINE vec3 position_from_barycentrics(vec3 p0, vec3 p1, vec3 p2, realv u, realv v) {
    return v3_add(v3_add(v3_scale(p0, R(1) - u - v), v3_scale(p1, u)), v3_scale(p2, v));
}

// The vertex normals blended with the same weights and normalized; where they cancel (a
// zero sum), the geometric normal ng stands in, normalized only in a block that needs it.
// kappa, unless 0: 1 / |N| of the blend N (1 where it cancels), the factor by which the
// blend's rounding grows in the unit normal (the blind-spot test of directional lights,
// lights_at.h).
PC_INLINE vec3 interpolate_normal(vec3 n0, vec3 n1, vec3 n2, realv u, realv v, vec3 ng,
                                  realv *kappa) {
    vec3 n = position_from_barycentrics(n0, n1, n2, u, v);
    realv len2 = v3_dot(n, n);
    maskv cancelled = len2 <= R(0);
    if (any_lane(cancelled))
        n = v3_pick(cancelled, v3_safe_normalize(ng), n);
    realv inv_length = rsqrt_lanes(pick(cancelled, (realv)(R(1)), len2));
    if (kappa)
        *kappa = inv_length;
    return v3_scale(n, inv_length);
}

// Two-sided lighting: where the viewer sees the back of the triangle (ng.v < 0), the normal
// is turned to face the viewer, so the back is lit as a front.
PC_INLINE vec3 face_forward(vec3 n, vec3 ng, vec3 view) {
    return v3_pick(v3_dot(ng, view) < R(0), v3_neg(n), n);
}

// The three corners' positions and normals of each lane's triangle, and its material. A block
// inside one large triangle (a floor, a wall: the common case) reads them once; misses read
// triangle 0.
PC_INLINE void gather_triangles(__global const float *positions, __global const float *normals,
                             __global const int4 *triangles, int_lanes prim, vec3 *p, vec3 *nv,
                             int_lanes *material) {
    if (all_lanes_equal(prim.v)) {
        int4 f = triangles[prim.s[0] > 0 ? prim.s[0] : 0];
        material->v = (intv)(f.w);
        int corner[3] = {f.x, f.y, f.z};
        for (int c = 0; c < 3; ++c) {
            __global const float *a = positions + 3 * corner[c], *b = normals + 3 * corner[c];
            p[c] = v3_uniform(a[0], a[1], a[2]);
            nv[c] = v3_uniform(b[0], b[1], b[2]);
        }
        return;
    }
    vec3_lanes pl[3], nl[3];
    for (int k = 0; k < VW; ++k) {
        int4 f = triangles[prim.s[k] > 0 ? prim.s[k] : 0];
        material->s[k] = f.w;
        int corner[3] = {f.x, f.y, f.z};
        for (int c = 0; c < 3; ++c) {
            SET_LANE(pl[c], k, positions + 3 * corner[c]);
            SET_LANE(nl[c], k, normals + 3 * corner[c]);
        }
    }
    for (int c = 0; c < 3; ++c) {
        p[c] = lanes_vec3(pl[c]);
        nv[c] = lanes_vec3(nl[c]);
    }
}

#if PC_WIDE
// (1 - u - v) a + u b + v c in float64, as the reference computes it from the float32 inputs.
PC_INLINE wvec3 wide_barycentric(vec3 a, vec3 b, vec3 c, widev u, widev v) {
    return w3_add(w3_add(w3_scale(widen(a), 1.0 - u - v), w3_scale(widen(b), u)),
                  w3_scale(widen(c), v));
}
#endif

#if PC_LARGE_TRIANGLES
// The lanes whose own triangle is large (LARGE_TRIANGLE_BIT of blind_spot.py's word), in a
// block whose marks (`tested`) have the bit: each lane's p follows its own triangle, not its
// neighbours' (a small triangle's lane keeps the float32 blend the contract allows it).
PC_INLINE maskv large_lanes(__global const uint *face_lights, int_lanes prim, uint tested) {
    if (!(tested & LARGE_TRIANGLE_BIT))
        return (maskv)(0);
    if (all_lanes_equal(prim.v))
        return (maskv)(-1);
    int_lanes large;
    for (int k = 0; k < VW; ++k)
        large.s[k] = (face_lights[prim.s[k] + 1] & LARGE_TRIANGLE_BIT) != 0;
    return convert_maskv(large.v != 0);
}
#else
#define large_lanes(face_lights, prim, tested) ((maskv)(0))
#endif

// Position, normal and view vector at each lane's hit; the material index of each lane's
// triangle into `material`; the corners' positions and normals into `corners` (six), unless 0.
// large: the lanes whose triangle is large against its distance from the eye (large_lanes):
// the float32 blend would round p by u times the corners, not the u |p| that the blind-spot
// test's D (lights_at.h) and v assume, so p is the float64 blend rounded once (u |p| in each
// component).
PC_INLINE Surface surface_at(__global const float *positions, __global const float *normals,
                          __global const int4 *triangles, int_lanes prim, realv u, realv v,
                          int_lanes *material, vec3 *corners, const maskv large) {
    vec3 p[3], nv[3];
    gather_triangles(positions, normals, triangles, prim, p, nv, material);
    if (corners)
        for (int c = 0; c < 3; ++c) {
            corners[c] = p[c];
            corners[3 + c] = nv[c];
        }
    vec3 ng = v3_cross(v3_sub(p[1], p[0]), v3_sub(p[2], p[0]));
    Surface s;
    s.p = position_from_barycentrics(p[0], p[1], p[2], u, v);
#if PC_LARGE_TRIANGLES
    if (any_lane(large))
        s.p = v3_pick(large, narrow(wide_barycentric(p[0], p[1], p[2], convert_widev(u),
                                                     convert_widev(v))), s.p);
#endif
    s.v = v3_safe_normalize(v3_neg(s.p));  // the eye is the origin
    realv *kappa = 0;  // kept only where the blind-spot test may read it
#if PC_BLIND_SPOT
    kappa = &s.kappa;
#endif
    vec3 n = interpolate_normal(nv[0], nv[1], nv[2], u, v, ng, kappa);
    s.n = face_forward(n, ng, s.v);
    return s;
}

#if PC_WIDE
typedef struct {
    wvec3 p, n, v;  // as in Surface, in float64
} WideSurface;

// p of every lane in float64, from the same float32 corners and barycentrics; with
// parts >= 2, n too, and with parts >= 3 v, with float64's own square root and division
// (once a block: r.v = 1 stays exactly 1), n turned to the side the float32 normal s_n was
// turned to (face_forward), and where the vertex normals cancel, the float32 normal itself
// (an edge case of measure zero).
// corners: surface_at's, or 0 (gathered again).
PC_INLINE WideSurface wide_surface(SurfaceSource src, vec3 s_n, const int parts,
                                   const vec3 *corners) {
    widev u = convert_widev(load_floats(src.hit_u, src.base, src.n));
    widev v = convert_widev(load_floats(src.hit_v, src.base, src.n));
    vec3 p[3], nv[3];
    if (corners) {
        for (int c = 0; c < 3; ++c) {
            p[c] = corners[c];
            nv[c] = corners[3 + c];
        }
    } else {
        int_lanes prim = {load_prims(src.hit_prim, src.base, src.n)};
        int_lanes material;
        gather_triangles(src.positions, src.normals, src.triangles, prim, p, nv, &material);
    }
    WideSurface w;
    w.p = wide_barycentric(p[0], p[1], p[2], u, v);
    if (parts < 2)
        return w;
    wvec3 n = wide_barycentric(nv[0], nv[1], nv[2], u, v), n32 = widen(s_n);
    widev len2 = w3_dot(n, n);
    widemaskv cancelled = len2 <= 0.0;
    n = w3_scale(n, 1.0 / wide_sqrt(cancelled ? (widev)(1.0) : len2));
    n = w3_pick(w3_dot(n, n32) < 0.0, w3_scale(n, -1.0), n);
    w.n = w3_pick(cancelled, n32, n);
    if (parts >= 3)
        w.v = w3_safe_normalize(w3_scale(w.p, -1.0));
    return w;
}
#endif

#endif

// Each kind of light at a surface, as the kernel's light loop calls it (shade.cl): the light
// geometry (L - p, d, l, n.l) in float32, and in float64 where float32 cannot give it to the
// contract's precision (wide.h):
//  - the blind spot (PC_BLIND_SPOT): the float32 offset L - p is off by at most about
//      D = u (4 |p| + |L|)              (|.| the sum of the components' magnitudes: no sqrt),
//    the rounding of the hit position and of the light's (docs/lighting.md). That moves the
//    light's height above the surface's tangent plane, h = n.(L - p) = (n.l) d, by up to D,
//    so n.l by D/|h| relatively, and d by D/d relatively (att = 1/d^2 by 2D/d). A lane's light
//    geometry is computed in float64 where D > BLIND_SPOT_SLOPE d (the light nearer than
//    float32 resolves) or D > GRAZING_SLOPE h > -2D (a light at or near the surface's plane:
//    exactly in it, n.l = 0 and the image is black, not float32's noise; below -2D the true
//    h is negative as well, and the lane unlit in both); the slopes are the shares of the
//    fast bound left to the light's geometry (accuracy.py). Those lanes get n.l = h / d with
//    h from float64 n, p and L (on a tilted plane float32's rounding of n and l is not small
//    against n.l there), the near ones d and l in float64 too. The test runs only in a block
//    some of whose lanes' triangles may need it: the host marks each triangle with the
//    lights whose test can fire on it (blind_spot.py, a bit per light-table row), the kernel
//    ORs a block's marks once, and a block with none runs the code without the test
//    (shade.cl); a light no triangle is marked for has no test compiled in
//    (PC_BLIND_SPOT_ROW). A directional light's test is on n.l alone, near its terminator
//    (directional_light_tested): float32's n.l is off by a few u absolutely;
//  - a spot cone narrower than 1 / NARROW_CONE (PC_NARROW_CONE, compiled in for a scene that
//    has one): cd and the cone in float64 in the blocks of its penumbra (spot_cone_at);
//  - the float64 specular path (PC_WIDE_SPECULAR, phong.h) asks for l in float64
//    (wide_direction) in the blocks whose highlight it computes.
#ifndef PHONGCAST_LIGHTS_AT_H
#define PHONGCAST_LIGHTS_AT_H

#include "lights.h"
#include "material.h"
#include "surface.h"

// The block's float64 surface, computed the first time a light needs it: the position for
// the narrow cone, the normal besides for the blind spot, the view vector too for the
// specular path.
typedef struct {
#if PC_WIDE
    bool specular;  // some lane's material takes the float64 specular path
    int ready;      // the parts of s computed (wide_surface): 0 none, 1 p, 2 p n, 3 p n v
    WideSurface s;
    SurfaceSource src;
    const vec3 *corners;  // surface_at's corners, or 0: gathered again
#endif
#if !PC_WIDE
    int unused;  // C has no empty struct
#endif
} WideBlock;

#if PC_TESTED
// The light rows whose test some lane's triangle needs (bit r % BLIND_SPOT_BITS of the host's
// word for the triangle, at prim + 1: entry 0, a miss, has none), and LARGE_TRIANGLE_BIT
// where a lane's triangle is large (surface.h). A block inside one triangle reads one.
PC_INLINE uint block_marks(__global const uint *face_lights, int_lanes prim) {
    if (all_lanes_equal(prim.v))
        return face_lights[prim.s[0] + 1];
    uint lights = 0;
    for (int k = 0; k < VW; ++k)
        lights |= face_lights[prim.s[k] + 1];
    return lights;
}
#endif

#if PC_BLIND_SPOT
// |x| lane by lane and |x|, as comparisons: the built-in fabs is an out-of-line call on
// PoCL's CPU device even on a scalar, and a call in the light loop spills every vector
// register around it (seen in the disassembly: three a light cost the test most of its time)
PC_INLINE realv abs_lanes(realv x) {
    return x < R(0) ? -x : x;
}

PC_INLINE real abs_real(real x) {
    return x < R(0) ? -x : x;
}
#endif

// Whether the block takes the float64 specular path: some lane's material has a shininess
// above WIDE_SHININESS, where float32's bound exceeds the contract (accuracy.py).
PC_INLINE WideBlock wide_block(PhongMaterial m, SurfaceSource src, Surface s,
                               const vec3 *corners) {
    WideBlock w;
#if PC_WIDE
    w.src = src;
    w.corners = corners;
    w.specular = false;
#if PC_WIDE_SPECULAR
    w.specular = any_lane(m.sh > R(WIDE_SHININESS));
#endif
    w.ready = 0;
#endif
#if !PC_WIDE
    w.unused = 0;
#endif
    return w;
}

#if PC_WIDE
// The block's float64 surface with at least `parts` of it (wide_surface).
PC_INLINE WideSurface *wide_parts(Surface s, WideBlock *w, const int parts) {
    if (w->ready < parts) {
        w->s = wide_surface(w->src, s.n, parts, w->corners);
        w->ready = parts;
    }
    return &w->s;
}

PC_INLINE wvec3 wide_p(Surface s, WideBlock *w) {
    return wide_parts(s, w, 1)->p;
}

PC_INLINE WideSurface *wide_ready(Surface s, WideBlock *w) {
    return wide_parts(s, w, 3);
}

// l = (L - p) / d and d = max(|L - p|, DISTANCE_FLOOR) in float64, L from the row's float32
// position and its rounding error.
PC_INLINE wvec3 wide_offset_direction(__constant const real *row, wvec3 p, widev *d) {
    wvec3 to_light = w3_sub(row_wide3(row, L_POSITION, L_POSITION_LO), p);
    widev len2 = w3_dot(to_light, to_light);
    widemaskv far = len2 > DISTANCE_FLOOR * DISTANCE_FLOOR;
    widev inv_d = far ? wide_rsqrt(far ? len2 : (widev)(1.0)) : (widev)(1.0 / DISTANCE_FLOOR);
    *d = far ? len2 * inv_d : (widev)(DISTANCE_FLOOR);
    return w3_scale(to_light, inv_d);
}

// A directional light's l = -direction in float64: the row's float32 value plus its rounding
// error.
PC_INLINE wvec3 wide_sun_direction(__constant const real *row) {
    return w3_scale(row_wide3(row, L_DIRECTION, L_DIRECTION_LO), -1.0);
}

#if PC_WIDE_SPECULAR
// l in float64: from the position for point and spot lights, from the direction and its
// rounding error for directional ones.
PC_INLINE wvec3 wide_direction(IncidentLight in, WideSurface *s) {
    if (in.positional) {
        widev d;
        return wide_offset_direction(in.row, s->p, &d);
    }
    return wide_sun_direction(in.row);
}
#endif
#endif

// n.l at the surface, for add_light (phong.h).
PC_INLINE IncidentLight at_surface(IncidentLight in, Surface s) {
    in.n_dot_l = v3_dot(s.n, in.l);
    return in;
}

// (index and w: see point_light_tested)
PC_INLINE IncidentLight directional_light_at(__constant const real *row, const int index,
                                             Surface s, WideBlock *w) {
    return at_surface(directional_light(row, s.p), s);
}

#if PC_BLIND_SPOT
// Where float32's n.l cannot be trusted to n.l's share of the contract whatever the light:
// n and l are off by u in each component, so n.l by E = u (3 kappa + 5) absolutely
// (accuracy.py), which is more than the share where n.l is below this band (0.111 where
// kappa = 1); below -2E the true n.l is negative too, and the lane unlit either way. A
// directional light's whole test; a point or spot light's besides D's.
PC_INLINE maskv n_dot_l_band(realv n_dot_l, Surface s) {
    realv e = R(N_DOT_L_ERROR_SLOPE) * s.kappa + R(N_DOT_L_ERROR_FLOOR);
    return (n_dot_l < R(DIRECTIONAL_GRAZING_SLOPE) * s.kappa + R(DIRECTIONAL_GRAZING_FLOOR)) &
           (n_dot_l > R(-2) * e);
}

// The lanes where float32 cannot resolve this light, from the shading's own d and n.l: see
// the top of this file. D for each lane's |p| and this light. near: D > BLIND_SPOT_SLOPE d;
// the result: near, or D > GRAZING_SLOPE h > -2D, or, in auto (PC_POSITIONAL_BAND), n.l in
// the band where its float32 rounding alone is too large (n_dot_l_band; for a far light
// D / d is small, and D's grazing case covers only |n.l| < D / (64u d), as little as 1/64).
// Fast leaves the band out: it cost the benchmark scene about 1.1x, its wall being marked
// (docs/lighting.md).
PC_INLINE maskv blind_spot(__constant const real *row, Surface s, realv d, realv n_dot_l,
                           maskv *near) {
    vec3 p = s.p;
    real light = abs_real(row[L_POSITION]) + abs_real(row[L_POSITION + 1]) +
                 abs_real(row[L_POSITION + 2]);
    realv slack = R(4 * UNIT_ROUNDOFF) * (abs_lanes(p.x) + abs_lanes(p.y) + abs_lanes(p.z)) +
                  R(UNIT_ROUNDOFF) * light;
    realv h = n_dot_l * d;  // the light's height above the tangent plane
    *near = d < slack * R(1 / BLIND_SPOT_SLOPE);
    // where float32's h is below -2 slack, the true h is negative too: unlit either way
    maskv grazing = (h < slack * R(1 / GRAZING_SLOPE)) & (h > R(-2) * slack);
#if PC_POSITIONAL_BAND
    grazing |= n_dot_l_band(n_dot_l, s);
#endif
    return *near | grazing;
}

// A point light in a block some of whose lanes' triangles may be in its blind spot: the
// test, and float64 light geometry in the lanes it picks; elsewhere the same float32
// arithmetic as point_light_at. (index and w, unused by the kinds without a test, are there
// for the light loop's one call for every kind, shade.cl's ADD_LIGHTS_OF.)
PC_INLINE IncidentLight point_light_tested(__constant const real *row, const int index,
                                           Surface s, WideBlock *w) {
    realv d;
    vec3 l = point_direction(row, s.p, &d);
    realv n_dot_l = v3_dot(s.n, l);
    maskv near;
    maskv exact = blind_spot(row, s, d, n_dot_l, &near);
    if (any_lane(exact)) {
        WideSurface *ws = wide_parts(s, w, 2);  // p and n
        if (any_lane(near)) {  // d and l in float64 too: the light nearer than float32 resolves
            widev d64;
            wvec3 l64 = wide_offset_direction(row, ws->p, &d64);
            l = v3_pick(near, narrow(l64), l);
            d = pick(near, convert_realv(d64), d);
        }
        // n.l = h / d with h = n.(L - p) from float64 n, p and L: float32's n and l are off
        // by u in each component, which at a grazing light is not small against n.l (a
        // tilted plane); l and d, off by D / d <= BLIND_SPOT_SLOPE elsewhere, stay float32
        widev h = w3_dot(ws->n, w3_sub(row_wide3(row, L_POSITION, L_POSITION_LO), ws->p));
        n_dot_l = pick(exact, convert_realv(h) / d, n_dot_l);
    }
    IncidentLight in = point_light_from(row, l, d);
    in.n_dot_l = n_dot_l;
    return in;
}

// A directional light in a block some of whose lanes' triangles are marked for it: l is the
// row's float32 rounding of the unit direction and att is exact, so n.l carries the light's
// whole error, which float32 bounds absolutely: u (3 kappa + 5) (kappa = 1 / |N|, N the blend
// of the vertex normals: the blend's rounding grown by the normalization, the scaling's, l's
// rounding, the dot product's), and 8u relatively (accuracy.py). Where |n.l| is below
// DIRECTIONAL_GRAZING_SLOPE kappa + DIRECTIONAL_GRAZING_FLOOR, that could exceed n.l's share
// of the contract (80u, as a point light's), and the lane takes n.l from float64 n (rebuilt
// from the same float32 corners, normals and barycentrics) and l; the incident light's vector
// l stays float32 (off by u), as in a point light's grazing lane. A light just above a tilted
// plane's horizon: float32's n.l was 3.2e-3 off relatively at n.l = 1e-5
// (tests/test_blind_spot.py).
PC_INLINE IncidentLight directional_light_tested(__constant const real *row, const int index,
                                                 Surface s, WideBlock *w) {
    IncidentLight in = directional_light_at(row, index, s, w);
    maskv grazing = n_dot_l_band(in.n_dot_l, s);
    if (any_lane(grazing)) {
        widev n_dot_l = w3_dot(wide_parts(s, w, 2)->n, wide_sun_direction(row));
        in.n_dot_l = pick(grazing, convert_realv(n_dot_l), in.n_dot_l);
    }
    return in;
}

// Whether the block runs light-table row `index`'s test: `tested` holds the rows its lanes'
// triangles are marked for (0 in the copy of the kernel's code that most blocks run,
// shade.cl: there the test is no code). index is the row's number, a constant once the
// light loops unroll, for PC_BLIND_SPOT_ROW.
#define blind_spot_tested(index, tested) \
    (PC_BLIND_SPOT_ROW(index) && ((tested) & (1u << ((index) % BLIND_SPOT_BITS))))
#else
#define blind_spot_tested(index, tested) 0
#define directional_light_tested directional_light_at  // never called without PC_BLIND_SPOT
#define point_light_tested point_light_at
#define spot_light_tested spot_light_at
#endif

PC_INLINE IncidentLight point_light_at(__constant const real *row, const int index, Surface s,
                                       WideBlock *w) {
    return at_surface(point_light(row, s.p), s);
}

// The spot cone, given the point light: that of a narrow penumbra (1 / width above
// NARROW_CONE) in float64 where a lane may be in it (the float32 t of the cone within its
// error of [0, 1]): the width divides float32's rounding of cd and cos(outer) (accuracy.py).
PC_INLINE IncidentLight spot_cone_at(__constant const real *row, IncidentLight in, Surface s,
                                     WideBlock *w) {
#if PC_NARROW_CONE
    real inv_width = row[L_INV_CONE_WIDTH];
    if (inv_width > R(NARROW_CONE)) {
        realv cd = v3_dot(row_vec3(row, L_DIRECTION), v3_neg(in.l));
        realv t = (cd - row[L_COS_OUTER]) * inv_width;
        real slack = inv_width * R(16 * UNIT_ROUNDOFF);
        maskv penumbra = (t > -slack) & (t < R(1) + slack) & (in.att > R(0));
        if (any_lane(penumbra)) {
            widev d;
            wvec3 l = wide_offset_direction(row, wide_p(s, w), &d);
            widev cd64 = -w3_dot(row_wide3(row, L_DIRECTION, L_DIRECTION_LO), l);
            double cos_outer = (double)row[L_COS_OUTER] + (double)row[L_COS_OUTER_LO];
            widev c = (cd64 - cos_outer) * (double)inv_width;
            c = c > 0.0 ? (c < 1.0 ? c : (widev)(1.0)) : (widev)(0.0);
            in.att *= pick(penumbra, convert_realv(c * c), spot_cone(cd, row[L_COS_OUTER],
                                                                      inv_width));
            return in;
        }
    }
#endif
    return with_cone(row, in);
}

PC_INLINE IncidentLight spot_light_at(__constant const real *row, const int index, Surface s,
                                      WideBlock *w) {
    return spot_cone_at(row, point_light_at(row, index, s, w), s, w);
}

#if PC_BLIND_SPOT
PC_INLINE IncidentLight spot_light_tested(__constant const real *row, const int index,
                                          Surface s, WideBlock *w) {
    return spot_cone_at(row, point_light_tested(row, index, s, w), s, w);
}
#endif

#endif

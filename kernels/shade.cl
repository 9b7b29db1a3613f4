// Phong shading of primary hits: one work-item shades a block of VW consecutive pixels.
//
// Built for one scene configuration: N_DIRECTIONAL, N_POINT and N_SPOT are compile-time
// constants (the light loops unroll, a kind the scene lacks compiles to nothing), WRITE_<LAYER>
// says which layers besides the beauty the render keeps (the others are not stored: a
// beauty-only render writes 16 bytes a pixel instead of 80), SHADOWS whether lights are
// blocked (shadows.h), PHONG_ACCURATE and VW pick the precision and the vector width
// (real.h), and PC_BLIND_SPOT, PC_LARGE_TRIANGLES, PC_NARROW_CONE and PC_WIDE_SPECULAR the
// float64 parts of a float32 kernel (wide.h).
//
// Inputs: the hit buffer, the mesh (float xyz positions and normals, int4 triangles: three
// vertex indices and a material index, the object index of each triangle), the packed
// material, light and environment tables, the light rows whose blind-spot test each triangle
// may need and the large triangles (blind_spot.py; unread without PC_BLIND_SPOT or
// PC_LARGE_TRIANGLES), and the visibility bits of the shadow-casting lights (a placeholder
// without SHADOWS).
// Outputs: planar layers of n floats a channel: beauty RGBA (premultiplied), the four terms
// RGB, depth, normal, world position, ids (object, material); a layer that is not written gets
// a placeholder buffer. The host binds every argument by its
// name (opencl.py reads the names from the built kernel): SHADE_PARAMS below is the one
// statement of the argument order.

#include "hits.h"
#include "ids.h"
#include "layers.h"
#include "phong.h"
#include "shadows.h"

#if !defined(N_DIRECTIONAL) || !defined(N_POINT) || !defined(N_SPOT) ||            \
    !defined(WRITE_DIFFUSE) || !defined(WRITE_SPECULAR) || !defined(WRITE_AMBIENT) || \
    !defined(WRITE_EMISSIVE) || !defined(WRITE_DEPTH) || !defined(WRITE_NORMAL) ||     \
    !defined(WRITE_POSITION) || !defined(WRITE_ID) || !defined(E_DEPTH_MISS) ||        \
    !defined(BLIND_SPOT_BITS) || !defined(LARGE_TRIANGLE_BIT)
#error "N_DIRECTIONAL, N_POINT, N_SPOT, WRITE_* and the marks' bits must be defined"
#endif

// Every light of the table, kind after kind in the host's order (PC_LIGHT_KINDS): for each kind
// N_<KIND> rows, added by <kind>_light_at, blocked where its visibility bit says so (index:
// the row's number). The loops unroll; a kind with no light is no code. `tested`: the rows
// whose blind-spot test this block runs (lights_at.h), 0 in the copy of the code every block
// but a few runs, where the test is no code.
#define ADD_LIGHTS_OF(KIND, kind)                                                  \
    _Pragma("unroll") for (int k = 0; k < N_##KIND; ++k, row += LIGHT_FIELDS, ++index) \
        add_light(visible_light(blind_spot_tested(index, tested)                      \
                                ? kind##_light_tested(row, index, s, &wide)               \
                                : kind##_light_at(row, index, s, &wide),                  \
                                index, visibility, src.base, src.n), s, m, &wide, &acc);

PC_INLINE DirectLight direct_light(__constant const real *lights, Surface s, PhongMaterial m,
                                   SurfaceSource src, __global const uint *visibility,
                                   const uint tested, const vec3 *corners) {
    DirectLight acc = {v3_uniform(R(0), R(0), R(0)), v3_uniform(R(0), R(0), R(0))};
    // the lanes in float64, if any (lights_at.h)
    WideBlock wide = wide_block(m, src, s, corners);
    __constant const real *row = lights;
    int index = 0;
    PC_LIGHT_KINDS(ADD_LIGHTS_OF)
    return acc;
}

// The kernel's arguments, in order: the one statement of them (the kernel's signature and
// shade_block's), and SHADE_ARGS passes them on by name.
#define SHADE_PARAMS                                                                       \
    const int n, /* pixels */                                                              \
        __global const float *hit_t, __global const int *hit_prim,                         \
        __global const float *hit_u, __global const float *hit_v,                          \
        __global const float *positions, __global const float *normals,                    \
        __global const int4 *triangles, __global const int *face_object,                   \
        __global const uint *face_lights, /* PC_TESTED: blind_spot.py's marks */           \
        __global const real *materials, __constant const real *lights,                     \
        __constant const real *environment, /* tables.py's E_* layout */                   \
        __global const uint *visibility,    /* SHADOWS: words x n, else unused */          \
        __global float *out_beauty, __global float *out_diffuse,                           \
        __global float *out_specular, __global float *out_ambient,                         \
        __global float *out_emissive, __global float *out_depth,                           \
        __global float *out_normal, __global float *out_position, __global float *out_id
#define SHADE_ARGS                                                                         \
    n, hit_t, hit_prim, hit_u, hit_v, positions, normals, triangles, face_object,          \
        face_lights, materials, lights, environment, visibility, out_beauty, out_diffuse,   \
        out_specular, out_ambient, out_emissive, out_depth, out_normal, out_position, out_id

// One block of VW pixels from `base`, its lanes' triangles `prim`; `tested` as in
// ADD_LIGHTS_OF, with LARGE_TRIANGLE_BIT where some lane's triangle is large (surface.h).
PC_INLINE void shade_block(SHADE_PARAMS, const int base, int_lanes prim, const uint tested) {
    maskv hit = convert_maskv(prim.v >= 0);
    vec3 background = row_vec3(environment, E_BACKGROUND);  // premultiplied: 0 if transparent
    vec3 zero = v3_uniform(R(0), R(0), R(0));

    vec3 color = background, diffuse = zero, specular = zero, ambient = zero, emissive = zero;
    vec3 normal = zero, position = zero;
    int_lanes material = {(intv)(-1)};
    if (any_lane(hit)) {
        realv u = convert_realv(load_floats(hit_u, base, n));
        realv v = convert_realv(load_floats(hit_v, base, n));
        // the tested copy keeps a mixed block's corners for its float64 surface (gathered
        // again, they were most of its cost; one triangle's are cheaper to read again than to
        // keep through the light loop, measured); the other copy keeps none
        vec3 corners[6];
        vec3 *kept = tested && !all_lanes_equal(prim.v) ? corners : 0;
        Surface s = surface_at(positions, normals, triangles, prim, u, v, &material, kept,
                               large_lanes(face_lights, prim, tested));
        PhongMaterial m = material_at(materials, material);
        SurfaceSource src = {positions, normals, triangles, hit_prim, hit_u, hit_v, base, n};
        DirectLight direct = direct_light(lights, s, m, src, visibility, tested, kept);
        ambient = v3_pick(hit, v3_mul(row_vec3(environment, E_AMBIENT), m.m_a), zero);  // s_a m_a
        emissive = v3_pick(hit, m.m_e, zero);
        diffuse = v3_pick(hit, direct.diffuse, zero);
        specular = v3_pick(hit, direct.specular, zero);
        normal = v3_pick(hit, s.n, zero);
        // world position: s.p is camera-relative, the eye is added back (in the shading
        // precision: float32 in the fast kernel, docs/lighting.md)
        position = v3_pick(hit, v3_add(s.p, row_vec3(environment, E_EYE)), zero);
        color = v3_pick(hit, v3_add(v3_add(emissive, ambient), v3_add(diffuse, specular)),
                        background);
    }
    store_vec3(out_beauty, base, n, color);
    store_plane(plane_at(out_beauty, 3, n), base, n,
                pick(hit, (realv)(R(1)), (realv)(environment[E_ALPHA])));  // alpha
    // WRITE_* are 0 or 1 at build time: a layer the render does not keep compiles to nothing
    if (WRITE_DIFFUSE)
        store_vec3(out_diffuse, base, n, diffuse);
    if (WRITE_SPECULAR)
        store_vec3(out_specular, base, n, specular);
    if (WRITE_AMBIENT)
        store_vec3(out_ambient, base, n, ambient);
    if (WRITE_EMISSIVE)
        store_vec3(out_emissive, base, n, emissive);
    if (WRITE_NORMAL)
        store_vec3(out_normal, base, n, normal);
    if (WRITE_DEPTH)  // the hit buffer's t where a ray hit, the render's depth_miss elsewhere
        store_plane(out_depth, base, n, pick(hit, convert_realv(load_floats(hit_t, base, n)),
                                             (realv)(environment[E_DEPTH_MISS])));
    if (WRITE_POSITION)
        store_vec3(out_position, base, n, position);
    if (WRITE_ID) {
        realv object_id, material_id;
        ids_at(face_object, prim, material, &object_id, &material_id);
        store_plane(out_id, base, n, object_id);
        store_plane(plane_at(out_id, 1, n), base, n, material_id);
    }
}

#if PC_TESTED
// A block some of whose lanes' triangles are marked for a light's blind-spot test, or as
// large (surface.h): a second copy of the code, out of line, with the test. Inlined, or with
// the test in the light loop of the one copy, it cost a scene that never runs it 1.07-1.21x:
// its registers crowd the light loop every block runs (measured: bench/blind_spot.py,
// docs/lighting.md).
__attribute__((noinline)) void shade_tested_block(SHADE_PARAMS, const int base,
                                                  const intv prim, const uint tested) {
    int_lanes lanes = {prim};
    shade_block(SHADE_ARGS, base, lanes, tested);
}
#endif

__kernel void shade(SHADE_PARAMS) {
    const int base = get_global_id(0) * VW;
    if (base >= n)  // the grid is rounded up to whole work-groups
        return;
    int_lanes prim = {load_prims(hit_prim, base, n)};
#if PC_TESTED
    const uint tested = block_marks(face_lights, prim);
    // a few blocks: on triangles near a light or its terminator (and, in auto, on large
    // triangles: a wall's or floor's, which can be many). Marked unlikely: as a plain
    // branch, the block layout around it cost the other blocks 1.02-1.03x (measured)
    if (__builtin_expect(tested != 0, 0)) {
        shade_tested_block(SHADE_ARGS, base, prim.v, tested);
        return;
    }
#endif
    shade_block(SHADE_ARGS, base, prim, 0);
}

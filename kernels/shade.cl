// Phong shading of primary hits: one work-item per pixel.
//
// Built for one scene configuration: N_DIRECTIONAL, N_POINT and N_SPOT are compile-time
// constants (the light loops unroll, a kind the scene lacks compiles to nothing), and
// PHONG_ACCURATE picks the precision (real.h).
//
// Inputs: the hit buffer (pyhost/phongcast/hits.py: t, prim, u, v per pixel), the mesh
// (float3 positions and normals, int3 faces, a material per face) and the packed tables.
// Outputs: RGBA beauty, the four terms as RGB, depth and the shading normal.

#include "real.h"
#include "geometry.h"
#include "lights.h"
#include "phong.h"

#ifndef N_DIRECTIONAL
#error "N_DIRECTIONAL, N_POINT and N_SPOT must be defined when the program is built"
#endif

inline real3 load_vertex(__global const float *array, int index) {
    return convert_real3(vload3(index, array));
}

// Position, normal and view vector at the hit on triangle `prim`.
inline Surface surface_at(__global const float *positions, __global const float *normals,
                          __global const int *faces, int prim, real u, real v) {
    int3 f = vload3(prim, faces);
    real3 p0 = load_vertex(positions, f.x);
    real3 p1 = load_vertex(positions, f.y);
    real3 p2 = load_vertex(positions, f.z);
    real3 ng = cross(p1 - p0, p2 - p0);
    Surface s;
    s.p = position_from_barycentrics(p0, p1, p2, u, v);
    s.v = safe_normalize(-s.p);  // the eye is the origin
    real3 n = interpolate_normal(load_vertex(normals, f.x), load_vertex(normals, f.y),
                                 load_vertex(normals, f.z), u, v, safe_normalize(ng));
    s.n = face_forward(n, ng, s.v);
    return s;
}

__kernel void shade(__global const float *hit_t, __global const int *hit_prim,
                    __global const float *hit_u, __global const float *hit_v,
                    __global const float *positions, __global const float *normals,
                    __global const int *faces, __global const int *face_material,
                    __global const real *materials, __constant const real *lights,
                    __constant const real *environment,  // s_a RGB, background RGB
                    __global float *beauty, __global float *out_diffuse,
                    __global float *out_specular, __global float *out_ambient,
                    __global float *out_emissive, __global float *out_depth,
                    __global float *out_normal) {
    const int i = get_global_id(0);
    const int prim = hit_prim[i];
    if (prim < 0) {
        real3 background = load_real3(environment, 3);
        vstore4((float4)(convert_float3(background), 0.0f), i, beauty);
        vstore3((float3)(0.0f), i, out_diffuse);
        vstore3((float3)(0.0f), i, out_specular);
        vstore3((float3)(0.0f), i, out_ambient);
        vstore3((float3)(0.0f), i, out_emissive);
        vstore3((float3)(0.0f), i, out_normal);
        out_depth[i] = INFINITY;
        return;
    }
    Surface s = surface_at(positions, normals, faces, prim, (real)hit_u[i], (real)hit_v[i]);
    PhongMaterial m = load_material(materials, face_material[prim]);

    DirectLight direct = {(real3)(R(0)), (real3)(R(0))};
    const int point0 = N_DIRECTIONAL * LIGHT_FIELDS;
    const int spot0 = (N_DIRECTIONAL + N_POINT) * LIGHT_FIELDS;
#pragma unroll
    for (int k = 0; k < N_DIRECTIONAL; ++k)
        add_light(directional_light(lights + k * LIGHT_FIELDS), s, m, &direct);
#pragma unroll
    for (int k = 0; k < N_POINT; ++k)
        add_light(point_light(lights + point0 + k * LIGHT_FIELDS, s.p), s, m, &direct);
#pragma unroll
    for (int k = 0; k < N_SPOT; ++k)
        add_light(spot_light(lights + spot0 + k * LIGHT_FIELDS, s.p), s, m, &direct);

    real3 ambient = load_real3(environment, 0) * m.m_a;  // s_a * m_a
    real3 color = m.m_e + ambient + direct.diffuse + direct.specular;
    vstore4((float4)(convert_float3(color), 1.0f), i, beauty);
    vstore3(convert_float3(direct.diffuse), i, out_diffuse);
    vstore3(convert_float3(direct.specular), i, out_specular);
    vstore3(convert_float3(ambient), i, out_ambient);
    vstore3(convert_float3(m.m_e), i, out_emissive);
    vstore3(convert_float3(s.n), i, out_normal);
    out_depth[i] = hit_t[i];
}

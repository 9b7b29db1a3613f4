// Reading a block of VW pixels: the hit buffer (pyhost/phongcast/hits.py: t, prim, u, v, one
// array each) and, per lane, the triangle and material each pixel hit.
#ifndef PHONGCAST_HITS_H
#define PHONGCAST_HITS_H

#include "geometry.h"
#include "phong.h"

#define MATERIAL_FIELDS 16
#define M_DIFFUSE 0
#define M_SPECULAR 3
#define M_AMBIENT 6
#define M_EMISSIVE 9
#define M_SHININESS 12

// VW floats from `base`, whole-vector loads but for the image's last, partial block.
inline floatv load_floats(__global const float *a, int base, int n) {
    if (base + VW <= n)
        return vloadw(0, a + base);
    float_lanes x;
    for (int k = 0; k < VW; ++k)
        x.s[k] = base + k < n ? a[base + k] : 0.0f;
    return x.v;
}

// The triangle index of each lane; lanes past the image's end are misses (-1).
inline intv load_prims(__global const int *a, int base, int n) {
    if (base + VW <= n)
        return vloadw(0, a + base);
    int_lanes x;
    for (int k = 0; k < VW; ++k)
        x.s[k] = base + k < n ? a[base + k] : -1;
    return x.v;
}

typedef struct {
    real_lanes x, y, z;
} vec3_lanes;

inline void set_lane(vec3_lanes *a, int k, real3 value) {
    a->x.s[k] = value.x;
    a->y.s[k] = value.y;
    a->z.s[k] = value.z;
}

inline vec3 lanes_vec3(vec3_lanes a) {
    return v3(a.x.v, a.y.v, a.z.v);
}

// Position, normal and view vector at each lane's hit; misses read triangle 0, and their
// results are discarded by the caller.
inline Surface surface_at(__global const float *positions, __global const float *normals,
                          __global const int *faces, int_lanes prim, realv u, realv v) {
    vec3_lanes p0, p1, p2, n0, n1, n2;
    for (int k = 0; k < VW; ++k) {
        int3 f = vload3(max(prim.s[k], 0), faces);
        set_lane(&p0, k, convert_real3(vload3(f.x, positions)));
        set_lane(&p1, k, convert_real3(vload3(f.y, positions)));
        set_lane(&p2, k, convert_real3(vload3(f.z, positions)));
        set_lane(&n0, k, convert_real3(vload3(f.x, normals)));
        set_lane(&n1, k, convert_real3(vload3(f.y, normals)));
        set_lane(&n2, k, convert_real3(vload3(f.z, normals)));
    }
    vec3 a = lanes_vec3(p0), b = lanes_vec3(p1), c = lanes_vec3(p2);
    vec3 ng = v3_cross(v3_sub(b, a), v3_sub(c, a));
    Surface s;
    s.p = position_from_barycentrics(a, b, c, u, v);
    s.v = v3_safe_normalize(v3_neg(s.p));  // the eye is the origin
    vec3 n = interpolate_normal(lanes_vec3(n0), lanes_vec3(n1), lanes_vec3(n2), u, v,
                                v3_safe_normalize(ng));
    s.n = face_forward(n, ng, s.v);
    return s;
}

inline PhongMaterial material_row(__global const real *row) {
    PhongMaterial m;
    m.m_d = row_vec3(row, M_DIFFUSE);
    m.m_s = row_vec3(row, M_SPECULAR);
    m.m_a = row_vec3(row, M_AMBIENT);
    m.m_e = row_vec3(row, M_EMISSIVE);
    m.sh = (realv)(row[M_SHININESS]);
    return m;
}

// The material of each lane's triangle. A block inside one object, the common case, has one
// material: it is read once.
inline PhongMaterial material_at(__global const real *table, __global const int *face_material,
                                 int_lanes prim) {
    int_lanes id;
    for (int k = 0; k < VW; ++k)
        id.s[k] = face_material[max(prim.s[k], 0)];
    if (all(id.v == (intv)(id.s[0])))
        return material_row(table + id.s[0] * MATERIAL_FIELDS);
    vec3_lanes d, sp, a, e;
    real_lanes sh;
    for (int k = 0; k < VW; ++k) {
        __global const real *row = table + id.s[k] * MATERIAL_FIELDS;
        set_lane(&d, k, vload3(0, row + M_DIFFUSE));
        set_lane(&sp, k, vload3(0, row + M_SPECULAR));
        set_lane(&a, k, vload3(0, row + M_AMBIENT));
        set_lane(&e, k, vload3(0, row + M_EMISSIVE));
        sh.s[k] = row[M_SHININESS];
    }
    PhongMaterial m = {lanes_vec3(d), lanes_vec3(sp), lanes_vec3(a), lanes_vec3(e), sh.v};
    return m;
}

#endif

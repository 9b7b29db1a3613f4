// Reading a block of VW pixels: the hit buffer (pyhost/phongcast/hits.py: t, prim, u, v, one
// array each) and, per lane, the triangle and material each pixel hit. Triangles are int4
// records (three vertex indices, the material index), so one load per lane fetches both.
#ifndef PHONGCAST_HITS_H
#define PHONGCAST_HITS_H

#include "geometry.h"
#include "phong.h"

#ifndef M_SHININESS
#error "MATERIAL_FIELDS and M_* come from the host (shading.layout_defines)"
#endif

// VW floats from `base`, whole-vector loads but for the image's last, partial block.
PC_INLINE floatv load_floats(__global const float *a, int base, int n) {
    if (base + VW <= n)
        return LOAD_LANES(floatv, a + base);
    float_lanes x;
    for (int k = 0; k < VW; ++k)
        x.s[k] = base + k < n ? a[base + k] : 0.0f;
    return x.v;
}

// The triangle index of each lane; lanes past the image's end are misses (-1).
PC_INLINE intv load_prims(__global const int *a, int base, int n) {
    if (base + VW <= n)
        return LOAD_LANES(intv, a + base);
    int_lanes x;
    for (int k = 0; k < VW; ++k)
        x.s[k] = base + k < n ? a[base + k] : -1;
    return x.v;
}

typedef struct {
    real_lanes x, y, z;
} vec3_lanes;

// xyz of `row`, from any address space, as three scalar loads (vload3 is a call, real.h)
#define SET_LANE(a, k, row)          \
    do {                             \
        (a).x.s[k] = (row)[0];       \
        (a).y.s[k] = (row)[1];       \
        (a).z.s[k] = (row)[2];       \
    } while (0)

PC_INLINE vec3 lanes_vec3(vec3_lanes a) {
    return v3(a.x.v, a.y.v, a.z.v);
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

// Position, normal and view vector at each lane's hit; the material index of each lane's
// triangle into `material`.
PC_INLINE Surface surface_at(__global const float *positions, __global const float *normals,
                          __global const int4 *triangles, int_lanes prim, realv u, realv v,
                          int_lanes *material) {
    vec3 p[3], nv[3];
    gather_triangles(positions, normals, triangles, prim, p, nv, material);
    vec3 ng = v3_cross(v3_sub(p[1], p[0]), v3_sub(p[2], p[0]));
    Surface s;
    s.p = position_from_barycentrics(p[0], p[1], p[2], u, v);
    s.v = v3_safe_normalize(v3_neg(s.p));  // the eye is the origin
    vec3 n = interpolate_normal(nv[0], nv[1], nv[2], u, v, ng);
    s.n = face_forward(n, ng, s.v);
    return s;
}

PC_INLINE PhongMaterial material_row(__global const real *row) {
    PhongMaterial m;
    m.m_d = row_vec3(row, M_DIFFUSE);
    m.m_s = row_vec3(row, M_SPECULAR);
    m.m_a = row_vec3(row, M_AMBIENT);
    m.m_e = row_vec3(row, M_EMISSIVE);
    m.sh = (realv)(row[M_SHININESS]);
    m.cutoff = (realv)(row[M_HIGHLIGHT_CUTOFF]);
    return m;
}

// The material of each lane. A block inside one object, the common case, has one material:
// it is read once.
PC_INLINE PhongMaterial material_at(__global const real *table, int_lanes id) {
    if (all_lanes_equal(id.v))
        return material_row(table + id.s[0] * MATERIAL_FIELDS);
    vec3_lanes d, sp, a, e;
    real_lanes sh, cutoff;
    for (int k = 0; k < VW; ++k) {
        __global const real *row = table + id.s[k] * MATERIAL_FIELDS;
        SET_LANE(d, k, row + M_DIFFUSE);
        SET_LANE(sp, k, row + M_SPECULAR);
        SET_LANE(a, k, row + M_AMBIENT);
        SET_LANE(e, k, row + M_EMISSIVE);
        sh.s[k] = row[M_SHININESS];
        cutoff.s[k] = row[M_HIGHLIGHT_CUTOFF];
    }
    PhongMaterial m = {lanes_vec3(d), lanes_vec3(sp), lanes_vec3(a), lanes_vec3(e), sh.v,
                       cutoff.v};
    return m;
}

#endif

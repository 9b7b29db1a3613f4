// The Phong terms of one light, added into separate diffuse and specular accumulators.
#ifndef PHONGCAST_PHONG_H
#define PHONGCAST_PHONG_H

#include "real.h"
#include "geometry.h"
#include "lights.h"

#define MATERIAL_FIELDS 16
#define M_DIFFUSE 0
#define M_SPECULAR 3
#define M_AMBIENT 6
#define M_EMISSIVE 9
#define M_SHININESS 12

typedef struct {
    real3 m_d, m_s, m_a, m_e;
    real sh;
} PhongMaterial;

typedef struct {
    real3 diffuse;   // sum of att_i diff_i s_d,i * m_d
    real3 specular;  // sum of att_i spec_i s_s,i * m_s
} DirectLight;

inline PhongMaterial load_material(__global const real *table, int index) {
    __global const real *row = table + index * MATERIAL_FIELDS;
    PhongMaterial m;
    m.m_d = load_real3(row, M_DIFFUSE);
    m.m_s = load_real3(row, M_SPECULAR);
    m.m_a = load_real3(row, M_AMBIENT);
    m.m_e = load_real3(row, M_EMISSIVE);
    m.sh = row[M_SHININESS];
    return m;
}

// r = 2 n (n.l) - l
inline real3 reflect_light(real3 n, real3 l, real n_dot_l) {
    return R(2) * n_dot_l * n - l;
}

// max(n.l, 0)
inline real diffuse_factor(real n_dot_l) {
    return fmax(n_dot_l, R(0));
}

// x^sh for x in [0, 1], with x^0 = 1 for every x, 0^0 included (the limit as sh -> 0).
// OpenCL's powr(0, 0) is NaN, and exp2(sh * log2(x)) is NaN at x = 0, sh = 0: both are
// kept away from those inputs.
inline real specular_power(real x, real sh) {
    if (sh == R(0))
        return R(1);
    if (x <= R(0))
        return R(0);
#if PHONG_ACCURATE
    return pow(x, sh);
#else
    return exp2(sh * log2(x));
#endif
}

// max(r.v, 0)^sh where n.l > 0, else 0: no highlight on a face turned away from the light.
inline real specular_factor(real n_dot_l, real3 r, real3 v, real sh) {
    return n_dot_l > R(0) ? specular_power(fmax(dot(r, v), R(0)), sh) : R(0);
}

inline void add_light(IncidentLight in, Surface s, PhongMaterial m, DirectLight *acc) {
    real n_dot_l = dot(s.n, in.l);
    real3 r = reflect_light(s.n, in.l, n_dot_l);
    acc->diffuse += in.att * diffuse_factor(n_dot_l) * in.s_d * m.m_d;
    acc->specular += in.att * specular_factor(n_dot_l, r, s.v, m.sh) * in.s_s * m.m_s;
}

#endif

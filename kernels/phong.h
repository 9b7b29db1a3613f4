// The Phong terms of one light, added into separate diffuse and specular accumulators.
#ifndef PHONGCAST_PHONG_H
#define PHONGCAST_PHONG_H

#include "lights_at.h"
#include "power.h"

typedef struct {
    vec3 diffuse;   // sum of att_i diff_i s_d,i * m_d
    vec3 specular;  // sum of att_i spec_i s_s,i * m_s
} DirectLight;

// r = 2 n (n.l) - l
PC_INLINE vec3 reflect_light(vec3 n, vec3 l, realv n_dot_l) {
    return v3_sub(v3_scale(n, R(2) * n_dot_l), l);
}

// max(n.l, 0)
PC_INLINE realv diffuse_factor(realv n_dot_l) {
    return at_least(n_dot_l, R(0));
}

// max(r.v, 0)^sh where n.l > 0, else 0: no highlight on a face turned away from the light.
// Where no lane of the block is lit with r.v above the material's cutoff, every lane's x^sh
// is below what the accuracy contract can see (accuracy.highlight_cutoff), and no power is
// computed: at sh = 32, most of an image.
PC_INLINE realv specular_factor(realv n_dot_l, vec3 r, vec3 view, realv sh, realv cutoff) {
    realv x = at_least(v3_dot(r, view), R(0));
    maskv lit = n_dot_l > R(0);
    if (!any_lane(lit & (x > cutoff)))
        return (realv)(R(0));
    return pick(lit, specular_power(x, sh), (realv)(R(0)));
}

#if PC_WIDE_SPECULAR
// max(r.v, 0)^sh where n.l > 0 in float64, from n, l and v in float64: float32's rounding of
// r.v, about 16u, amplified sh times by the power, would exceed the contract above
// WIDE_SHININESS (accuracy.py). Only a block whose float32 highlight is not below the cutoff,
// with float32's slack (FLOAT_SLACK on n.l and r.v, so that no highlight float64 would
// keep is dropped), computes it; elsewhere x^sh is below what the contract sees.
#define FLOAT_SLACK R(64 * UNIT_ROUNDOFF)
PC_INLINE realv specular_factor_wide(IncidentLight in, realv n_dot_l, vec3 r, Surface s,
                                     PhongMaterial m, WideBlock *w) {
    maskv maybe = (n_dot_l > -FLOAT_SLACK) & (v3_dot(r, s.v) > m.cutoff - FLOAT_SLACK);
    if (!any_lane(maybe))
        return (realv)(R(0));
    WideSurface *ws = wide_ready(s, w);
    wvec3 l = wide_direction(in, ws);
    widev n_dot_l64 = w3_dot(ws->n, l);
    widev x = w3_dot(w3_sub(w3_scale(ws->n, 2.0 * n_dot_l64), l), ws->v);
    x = x > 0.0 ? x : (widev)(0.0);
    widemaskv lit = n_dot_l64 > 0.0;
    if (!any_lane(convert_maskv(lit & (x > convert_widev(m.cutoff)))))
        return (realv)(R(0));
    return pick(convert_maskv(lit), specular_power_of_wide(x, m.sh), (realv)(R(0)));
}
#endif

PC_INLINE void add_light(IncidentLight in, Surface s, PhongMaterial m, WideBlock *w,
                         DirectLight *acc) {
    if (!any_lane(in.att > R(0)))  // outside the range or the cone everywhere in the block
        return;
    realv n_dot_l = in.n_dot_l;
    vec3 r = reflect_light(s.n, in.l, n_dot_l);
    realv spec;
#if PC_WIDE_SPECULAR
    if (w->specular)
        spec = specular_factor_wide(in, n_dot_l, r, s, m, w);
    else
#endif
        spec = specular_factor(n_dot_l, r, s.v, m.sh, m.cutoff);
    acc->diffuse = v3_add(acc->diffuse,
                          v3_scale(v3_mul(in.s_d, m.m_d), in.att * diffuse_factor(n_dot_l)));
    acc->specular = v3_add(acc->specular, v3_scale(v3_mul(in.s_s, m.m_s), in.att * spec));
}

#endif

// The shading precision and the vector width, chosen when the program is built.
//
//   PHONG_ACCURATE 0 (fast):     float32 throughout.
//   PHONG_ACCURATE 1 (accurate): float64 from the moment the float32 inputs are read, so
//                                that the rounding of r.v near 1, amplified sh times by the
//                                power, stays below the 1e-5 contract.
//   VW: pixels per work-item. Every value below is a vector of VW lanes, one pixel a lane
//       (structure of arrays): PoCL's work-item vectorizer does not vectorize this kernel on
//       its own, so the code says it explicitly.
#ifndef PHONGCAST_REAL_H
#define PHONGCAST_REAL_H

#ifndef VW
#define VW 16
#endif
#define PC_CAT_(a, b) a##b
#define PC_CAT(a, b) PC_CAT_(a, b)

#if PHONG_ACCURATE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#define PC_REAL double
#define PC_MASK long  // the integer type of a comparison's lanes
#else
#define PC_REAL float
#define PC_MASK int
#endif

typedef PC_REAL real;
typedef PC_CAT(PC_REAL, VW) realv;
typedef PC_CAT(PC_MASK, VW) maskv;  // lanes all ones (true) or zero (false)
typedef PC_CAT(int, VW) intv;
typedef PC_CAT(float, VW) floatv;
#define convert_realv PC_CAT(convert_, PC_CAT(PC_REAL, VW))
#define convert_floatv PC_CAT(convert_float, VW)
#define convert_maskv PC_CAT(convert_, PC_CAT(PC_MASK, VW))

#define R(x) ((real)(x))  // a literal in the shading precision

// What PoCL's CPU device (3.0, LLVM 14) leaves as out-of-line calls, seen in the kernels'
// disassembly, is avoided where it was hot: a call per helper moved every vec3 through the
// stack.
//  - Every helper is inlined, not only the small ones LLVM picks.
#define PC_INLINE inline __attribute__((always_inline))
//  - Lane vectors are loaded and stored through pointers to these element-aligned types, not
//    by vload16 and vstore16 (calls): one unaligned vector move each. (vload3 and max(int)
//    were calls too: hits.h reads xyz as three scalars and clamps with a comparison.)
typedef realv __attribute__((aligned(sizeof(real)))) realv_unaligned;
typedef floatv __attribute__((aligned(4))) floatv_unaligned;
typedef intv __attribute__((aligned(4))) intv_unaligned;
#define LOAD_LANES(type, p) (*(__global const PC_CAT(type, _unaligned) *)(p))
#define STORE_LANES(type, p, value) (*(__global PC_CAT(type, _unaligned) *)(p) = (value))

// Lane access for gathers: OpenCL vectors cannot be indexed by a variable.
typedef union { realv v; real s[VW]; } real_lanes;
typedef union { intv v; int s[VW]; } int_lanes;
typedef union { floatv v; float s[VW]; } float_lanes;

// The lane-wise choice and bounds, written as comparisons: on PoCL's CPU device the
// built-ins select, fmax, fmin and clamp on vectors cost 2-4 times as much as the operator
// (measured), which LLVM turns into the same blend and min/max instructions.

// Whether any (all) lanes of a comparison are true, by halving: the built-in any() and all()
// are out-of-line calls on PoCL's CPU device, 3-4 times the cost of this (measured).
#if VW == 16
#define PC_REDUCE(type, op, m)                                      \
    PC_CAT(type, 8) h8 = m.lo op m.hi;                              \
    PC_CAT(type, 4) h4 = h8.lo op h8.hi;
#elif VW == 8
#define PC_REDUCE(type, op, m) PC_CAT(type, 4) h4 = m.lo op m.hi;
#else
#error "VW must be 8 or 16"
#endif

PC_INLINE bool any_lane(maskv m) {
    PC_REDUCE(PC_MASK, |, m)
    PC_CAT(PC_MASK, 2) h2 = h4.lo | h4.hi;
    return (h2.x | h2.y) != 0;
}

PC_INLINE bool all_lanes_equal(intv x) {  // every lane equal to lane 0
    intv same = x == (intv)(x.s0);
    PC_REDUCE(int, &, same)
    int2 h2 = h4.lo & h4.hi;
    return (h2.x & h2.y) != 0;
}

// c ? a : b, lane by lane.
PC_INLINE realv pick(maskv c, realv a, realv b) {
    return c ? a : b;
}

//  - sqrt and rsqrt on vectors are calls too. On double lanes the scalar built-in lane by
//    lane, merged into vector square roots by LLVM, is faster (31 ms against 37 for a 1080p
//    beauty, measured); on float lanes it is slower (21 against 13 ms): the call stays.
#if PHONG_ACCURATE
PC_INLINE realv sqrt_lanes(realv x) {
    real_lanes a = {x};
    for (int k = 0; k < VW; ++k)
        a.s[k] = __builtin_sqrt(a.s[k]);
    return a.v;
}
#define rsqrt_lanes(x) (R(1) / sqrt_lanes(x))
#else
#define sqrt_lanes sqrt
#define rsqrt_lanes rsqrt
#endif

// max(x, lo) and min(x, hi) against a scalar bound; a NaN lane gives the bound.
PC_INLINE realv at_least(realv x, real lo) {
    return x > lo ? x : (realv)(lo);
}

PC_INLINE realv at_most(realv x, real hi) {
    return x < hi ? x : (realv)(hi);
}

#endif

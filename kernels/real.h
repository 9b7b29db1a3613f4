// The shading precision, chosen when the program is built.
//   fast:     float32 throughout.
//   accurate: float64 from the moment the float32 inputs are read, so that the rounding of
//             r.v near 1, amplified sh times by the power, stays below the 1e-5 contract.
#ifndef PHONGCAST_REAL_H
#define PHONGCAST_REAL_H

#if PHONG_ACCURATE
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
typedef double real;
typedef double3 real3;
#define convert_real3 convert_double3
#else
typedef float real;
typedef float3 real3;
#define convert_real3 convert_float3
#endif

#define R(x) ((real)(x))  // a literal in the shading precision

// Reads three consecutive reals of a packed table.
#define load_real3(table, offset) ((real3)((table)[(offset)], (table)[(offset) + 1], (table)[(offset) + 2]))

#endif

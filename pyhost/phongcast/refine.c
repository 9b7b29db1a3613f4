/* refine.c: adaptive sampling's discontinuity test (phongcast.refine, docs/antialiasing.md)
 * in one pass over the first pass's hits and beauty, for phongcast.refine.discontinuities.
 * Built into the same library as embree_packets.c (it needs nothing of Embree) and called
 * through ctypes, which releases the GIL: Python threads test bands of rows side by side.
 *
 * The arithmetic is NumPy's in refine._band, in float32 and in the same order (no FMA:
 * -ffp-contract=off), so that both give the same pixels bit for bit (tests/test_antialias.py
 * compares them). No libc: the library links against nothing.
 */

/* The per-image inputs: the hits (prim: -1 on a miss, t: +inf on a miss) and the beauty's
 * red, green and blue planes (rgb + c * plane); per triangle, with one more entry for a
 * miss at index faces, its surface id (object and material) and its unit normal, (3, faces +
 * 1) row-major. */
struct pc_refine_image {
    int width;
    int height;
    const int* prim;
    const float* t;
    const float* rgb;
    long plane;
    const long* surface;
    const float* normals;
    long faces;
};

/* The thresholds as refine.py has them in float32: DEPTH_JUMP, cos(NORMAL_ANGLE),
 * 1 - CONTRAST and CONTRAST_FLOOR; far is refine.FAR, a miss's depth. */
struct pc_refine_limits {
    float depth_jump;
    float cos_limit;
    float keep;
    float floor;
    float far;
};

static float min_f(float a, float b) { return a < b ? a : b; }

static float max_f(float a, float b) { return a > b ? a : b; }

/* The unit geometric normal of each of faces[0..count) (vertex indices into positions, both
 * n x 3 row-major), as refine.face_normals computes it in NumPy: e1 = p1 - p0, e2 = p2 - p0,
 * n = e1 x e2 (each component a product minus a product, as np.cross), divided by
 * sqrt((n0 n0 + n1 n1) + n2 n2), 0 where that is 0; out is (3, stride) row-major. */
void pc_face_normals(const float* positions, const int* faces, long count, long stride,
                     float* out) {
    long f;
    int c;
    for (f = 0; f < count; f++) {
        const float* p0 = positions + 3 * (long)faces[3 * f];
        const float* p1 = positions + 3 * (long)faces[3 * f + 1];
        const float* p2 = positions + 3 * (long)faces[3 * f + 2];
        float e1[3], e2[3], n[3], length;
        for (c = 0; c < 3; c++) {
            e1[c] = p1[c] - p0[c];
            e2[c] = p2[c] - p0[c];
        }
        n[0] = e1[1] * e2[2] - e1[2] * e2[1];
        n[1] = e1[2] * e2[0] - e1[0] * e2[2];
        n[2] = e1[0] * e2[1] - e1[1] * e2[0];
        length = n[0] * n[0];
        length += n[1] * n[1];
        length += n[2] * n[2];
        length = __builtin_sqrtf(length);
        for (c = 0; c < 3; c++) out[c * stride + f] = length > 0 ? n[c] / length : 0.0f;
    }
}

/* One row of pixels as the test reads them, each a plane of width values: the surface id,
 * the depth (a miss's far), the normal's three components, the floored colour's three. */
struct pc_row {
    long* id;
    float* v[7];
};

#define V_T 0
#define V_N 1 /* V_N, V_N + 1, V_N + 2 */
#define V_C 4 /* V_C, V_C + 1, V_C + 2 */

/* Row r of the image into `row`. */
static void load_row(const struct pc_refine_image* im, const struct pc_refine_limits* lim,
                     int r, const struct pc_row* row) {
    long stride = im->faces + 1, x, base = (long)r * im->width;
    int c;
    for (x = 0; x < im->width; x++) {
        long p = base + x, f = im->prim[p] < 0 ? im->faces : im->prim[p];
        row->id[x] = im->surface[f];
        row->v[V_T][x] = min_f(im->t[p], lim->far);
        for (c = 0; c < 3; c++) {
            row->v[V_N + c][x] = im->normals[c * stride + f];
            row->v[V_C + c][x] = max_f(im->rgb[c * im->plane + p], lim->floor);
        }
    }
}

/* flags[i] = whether pixel i of row a and pixel i + shift of row b are discontinuous, for i
 * in [from, to): another surface (or a hit beside a miss), a depth jump, normals turned too
 * far, a colour contrast in a channel. All of them, branch-free over the row's planes: the
 * compiler vectorizes it. */
static void differ(const struct pc_row* a, const struct pc_row* b, long from, long to,
                   long shift, const struct pc_refine_limits* lim,
                   unsigned char* __restrict flags) {
    const long* __restrict ia = a->id;
    const long* __restrict ib = b->id + shift;
    const float* __restrict ta = a->v[V_T];
    const float* __restrict tb = b->v[V_T] + shift;
    const float* __restrict na0 = a->v[V_N];
    const float* __restrict na1 = a->v[V_N + 1];
    const float* __restrict na2 = a->v[V_N + 2];
    const float* __restrict nb0 = b->v[V_N] + shift;
    const float* __restrict nb1 = b->v[V_N + 1] + shift;
    const float* __restrict nb2 = b->v[V_N + 2] + shift;
    const float* __restrict ca0 = a->v[V_C];
    const float* __restrict ca1 = a->v[V_C + 1];
    const float* __restrict ca2 = a->v[V_C + 2];
    const float* __restrict cb0 = b->v[V_C] + shift;
    const float* __restrict cb1 = b->v[V_C + 1] + shift;
    const float* __restrict cb2 = b->v[V_C + 2] + shift;
    float depth_jump = lim->depth_jump, cos_limit = lim->cos_limit, keep = lim->keep;
    long i;
    for (i = from; i < to; i++) {
        float dot = na0[i] * nb0[i];
        int out;
        dot += na1[i] * nb1[i];
        dot += na2[i] * nb2[i];
        out = (ia[i] != ib[i]) |
              (__builtin_fabsf(ta[i] - tb[i]) > min_f(ta[i], tb[i]) * depth_jump) |
              (dot < cos_limit);
        out |= min_f(ca0[i], cb0[i]) < keep * max_f(ca0[i], cb0[i]);
        out |= min_f(ca1[i], cb1[i]) < keep * max_f(ca1[i], cb1[i]);
        out |= min_f(ca2[i], cb2[i]) < keep * max_f(ca2[i], cb2[i]);
        flags[i] = (unsigned char)out;
    }
}

/* The pairs (a[i], b[i + shift]) for i in [from, to): both pixels of each discontinuous one
 * marked, in ma[i] and mb[i + shift]. */
static void pairs(const struct pc_row* a, const struct pc_row* b, long from, long to,
                  long shift, const struct pc_refine_limits* lim, unsigned char* flags,
                  unsigned char* ma, unsigned char* mb) {
    long i;
    differ(a, b, from, to, shift, lim, flags);
    for (i = from; i < to; i++) ma[i] |= flags[i];
    for (i = from; i < to; i++) mb[i + shift] |= flags[i];
}

/* Bytes of the scratch pc_discontinuities needs for an image `width` wide: two rows of
 * planes and a row of flags. */
long pc_refine_scratch(int width) {
    return 2L * width * (long)(sizeof(long) + 7 * sizeof(float)) + width;
}

/* Sets refine[p] = 1 (refine: width x height, row-major, zeroed) at both pixels of every
 * discontinuous pair whose first pixel lies in rows [row0, row1): the pairs with the pixel to
 * the right, below, below right and below left (refine._PAIRS), so each pair of neighbours
 * is seen once over the image. The marks in row row1 (a pair's second pixel, below the band)
 * go to spill (width bytes, zeroed) instead, for the caller to OR into the image: threads
 * testing neighbouring bands never write the same byte. scratch: pc_refine_scratch(width)
 * bytes, 8-byte aligned, one per thread. Returns 0, or -1 on bad arguments. */
int pc_discontinuities(const struct pc_refine_image* im, const struct pc_refine_limits* lim,
                       int row0, int row1, unsigned char* refine, unsigned char* spill,
                       void* scratch) {
    long w = im->width;
    float* planes = (float*)((long*)scratch + 2 * w);
    unsigned char* flags = (unsigned char*)(planes + 14 * w);
    struct pc_row rows[2];
    int r, k, c;
    if (row0 < 0 || row1 > im->height || row0 > row1 || w <= 0) return -1;
    for (k = 0; k < 2; k++) {
        rows[k].id = (long*)scratch + k * w;
        for (c = 0; c < 7; c++) rows[k].v[c] = planes + (k * 7 + c) * w;
    }
    if (row0 < row1) load_row(im, lim, row0, &rows[0]);
    for (r = row0; r < row1; r++) {
        const struct pc_row* a = &rows[(r - row0) & 1];
        const struct pc_row* b = &rows[(r - row0 + 1) & 1];
        unsigned char* here = refine + (long)r * w;
        unsigned char* next = r + 1 == row1 ? spill : here + w;
        pairs(a, a, 0, w - 1, 1, lim, flags, here, here);
        if (r + 1 >= im->height) continue;
        load_row(im, lim, r + 1, b);
        pairs(a, b, 0, w, 0, lim, flags, here, next);
        pairs(a, b, 0, w - 1, 1, lim, flags, here, next);
        pairs(a, b, 1, w, -1, lim, flags, here, next);
    }
    return 0;
}

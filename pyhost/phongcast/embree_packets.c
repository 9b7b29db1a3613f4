/* embree_packets.c: primary rays of a pinhole camera (through the pixel centres, or through
 * the sub-pixel samples of antialiasing) traced as coherent 16-ray packets through Embree 4
 * (rtcIntersect16), and shadow rays 16 at a time (rtcOccluded16): from arrays
 * (pc_occluded), or aimed here from the hit buffer at the lights (pc_trace_shadows), for
 * phongcast.embree and phongcast.shadows (docs/tracing.md, docs/lighting.md).
 *
 * The shim includes no header and links against nothing: Embree's entry points are passed
 * in as a function pointer (phongcast.embree resolves it from the libembree4 that embreex
 * ships, whatever its hashed file name), so one build of this file serves any Embree 4.x
 * whose packet layout the Python side has probed. It is a plain shared library loaded with
 * ctypes, not a CPython module: ctypes releases the GIL for the call, so Python threads
 * trace bands of the image side by side.
 *
 * Ray generation matches phongcast.camera.CameraFrame.directions bit for bit: the pixel
 * centre's x, y on the image plane are computed in double in NumPy's order of operations and
 * rounded to float; the direction is then ((f + x r) + y u) * (1 / sqrt((1 + x x) + y y)) in
 * float, per component. Build with floating-point contraction off (-ffp-contract=off): an
 * FMA would change the last bit (setup.py does; phongcast.embree checks it at start).
 * Sub-pixel samples (pc_trace_samples) are made the same way from the positions of
 * phongcast.samples.SamplePattern, which the shim computes by the same hash, bit for bit.
 */

#define PC_ABI_VERSION 8

typedef unsigned long pc_size_t;

/* Words of 16 lanes in the packet buffer: RTCRay16 has 12 (org xyz, tnear, dir xyz, time,
 * tfar, mask, id, flags), RTCHit16 7 + RTC_MAX_INSTANCE_LEVEL_COUNT (instID) + the same
 * again from Embree 4.3 on (instPrimID): 21 for a level count of 1. The buffer is bigger
 * (PC_WORDS): the Python side probes which words Embree writes and refuses the shim when
 * it writes past PC_WORDS. */
#define PC_WORDS 32
#define W_ORG_X 0
#define W_ORG_Y 1
#define W_ORG_Z 2
#define W_TNEAR 3
#define W_DIR_X 4
#define W_DIR_Y 5
#define W_DIR_Z 6
#define W_TIME 7
#define W_TFAR 8
#define W_MASK 9
#define W_ID 10
#define W_FLAGS 11
#define W_U 15
#define W_V 16
#define W_PRIM 17
#define W_GEOM 18
#define W_INST 19

#define INVALID_ID 0xFFFFFFFFu

/* A superset of Embree 4's RTCIntersectArguments { flags, feature_mask, context, filter,
 * intersect [, minWidthDistanceFactor when built with EMBREE_MIN_WIDTH] }: the tail past
 * what the library reads stays zero. */
struct pc_intersect_args {
    unsigned int flags;
    unsigned int feature_mask;
    void* context;
    void* filter;
    void* intersect;
    float min_width_distance_factor;
    unsigned int pad[7];
};

typedef void (*pc_intersect16_fn)(const int* valid, void* scene, void* rayhit, void* args);

/* The camera: frame[0..2] right, [3..5] up, [6..8] forward (each rounded to float as
 * CameraFrame.directions does); tan_half_fov is the double the Python frame holds. */
struct pc_camera {
    float right[3];
    float up[3];
    float forward[3];
    float pad0;
    double tan_half_fov;
};

union pc_bits {
    float f;
    unsigned int u;
};

int pc_abi_version(void) { return PC_ABI_VERSION; }

int pc_packet_words(void) { return PC_WORDS; }

/* x on the image plane of the image point x (pixel units), as NumPy computes
 * ((2 * x / W - 1) * h * W / H).astype(float32) (CameraFrame.directions_at). */
static float image_x(double x, int width, int height, double h) {
    double a = 2.0 * x;
    a = a / (double)width;
    a = a - 1.0;
    a = a * h;
    a = a * (double)width;
    a = a / (double)height;
    return (float)a;
}

/* y on the image plane of the image point y: ((1 - 2 * y / H) * h).astype(float32). */
static float image_y(double y, int height, double h) {
    double a = 2.0 * y;
    a = a / (double)height;
    a = 1.0 - a;
    a = a * h;
    return (float)a;
}

/* x of the centre of pixel column i, as CameraFrame.directions computes
 * ((2 * (arange(W) + 0.5) / W - 1) * h * W / H).astype(float32): i + 0.5 is exact. */
static float pixel_x(int i, int width, int height, double h) {
    return image_x((double)i + 0.5, width, height, h);
}

/* y of the centre of pixel row j: ((1 - 2 * (arange(row0, row1) + 0.5) / H) * h). */
static float pixel_y(int j, int height, double h) {
    return image_y((double)j + 0.5, height, h);
}

/* Column terms of the direction, for columns [0, width): per column c, xs[4c..4c+3] =
 * 1 + x x, f_x + x r_x, f_y + x r_y, f_z + x r_z. */
static void column_terms(const struct pc_camera* cam, int width, int height, float* xs) {
    double h = cam->tan_half_fov;
    int c;
    for (c = 0; c < width; c++) {
        float x = pixel_x(c, width, height, h);
        float* o = xs + 4 * c;
        o[0] = 1.0f + x * x;
        o[1] = cam->forward[0] + x * cam->right[0];
        o[2] = cam->forward[1] + x * cam->right[1];
        o[3] = cam->forward[2] + x * cam->right[2];
    }
}

static float infinity(void) {
    union pc_bits b;
    b.u = 0x7F800000u;
    return b.f;
}

/* Lane k of the packet made ready for a new ray: no hit yet, up to +inf. */
static void lane_open(float* pk, int k) {
    unsigned int* pku = (unsigned int*)pk;
    pk[W_TFAR * 16 + k] = infinity();
    pku[W_GEOM * 16 + k] = INVALID_ID;
    pku[W_INST * 16 + k] = INVALID_ID;
}

/* Lane k of the packet made ready for a ray along d. */
static void lane_ray(float* pk, int k, float dx, float dy, float dz) {
    pk[W_DIR_X * 16 + k] = dx;
    pk[W_DIR_Y * 16 + k] = dy;
    pk[W_DIR_Z * 16 + k] = dz;
    lane_open(pk, k);
}

/* Lane k's hit into item p of t (+inf on a miss), prim (-1), u, v (0). */
static void store_hit(const float* pk, int k, long p, float* t, int* prim, float* u,
                      float* v) {
    const unsigned int* pku = (const unsigned int*)pk;
    if (pku[W_GEOM * 16 + k] != INVALID_ID) {
        t[p] = pk[W_TFAR * 16 + k];
        prim[p] = (int)pku[W_PRIM * 16 + k];
        u[p] = pk[W_U * 16 + k];
        v[p] = pk[W_V * 16 + k];
    } else {
        t[p] = infinity();
        prim[p] = -1;
        u[p] = 0.0f;
        v[p] = 0.0f;
    }
}

/* The next n items (rows, pixels) of those the threads share through *counter. */
static int grab(int* counter, int n) {
#if defined(__x86_64__) || defined(__i386__)
    int r = n;
    __asm__ __volatile__("lock xaddl %0, %1" : "+r"(r), "+m"(*counter) : : "memory");
    return r;
#else
    return __atomic_fetch_add(counter, n, 0);
#endif
}

/* The next band of rows [*band0, *band1) of the rows up to row1 that the threads share
 * through *next_row, band_rows at a time; 0 when none is left. */
static int next_band(int* next_row, int band_rows, int row1, int* band0, int* band1) {
    *band0 = grab(next_row, band_rows);
    if (*band0 >= row1) return 0;
    *band1 = *band0 + band_rows < row1 ? *band0 + band_rows : row1;
    return 1;
}

/* A packet of 16 rays and its valid mask, 64-byte aligned within the struct's buffers (the
 * compilers' alignment attributes differ; doing it by hand works with any), with the query's
 * arguments. Not to be copied: pk and valid point into it. */
struct pc_packet {
    char packet_raw[PC_WORDS * 16 * 4 + 64];
    char valid_raw[16 * 4 + 64];
    float* pk;
    unsigned int* pku;
    int* valid;
    struct pc_intersect_args args; /* RTCOccludedArguments has the same fields */
};

/* What Embree only reads stays as set here: origin, tnear (0), time, mask, id, flags. */
static void packet_init(struct pc_packet* p, unsigned int query_flags) {
    int k;
    p->pk = (float*)(((pc_size_t)p->packet_raw + 63) & ~(pc_size_t)63);
    p->pku = (unsigned int*)p->pk;
    p->valid = (int*)(((pc_size_t)p->valid_raw + 63) & ~(pc_size_t)63);
    {
        char* a = (char*)&p->args;
        for (k = 0; k < (int)sizeof p->args; k++) a[k] = 0;
    }
    p->args.flags = query_flags;
    p->args.feature_mask = 0xFFFFFFFFu; /* RTC_FEATURE_FLAG_ALL */
    for (k = 0; k < PC_WORDS * 16; k++) p->pku[k] = 0;
    for (k = 0; k < 16; k++) {
        p->pku[W_MASK * 16 + k] = 0xFFFFFFFFu;
        p->pku[W_ID * 16 + k] = (unsigned int)k;
    }
}

/* After rtcOccluded16: whether lane k's ray is blocked (Embree sets its tfar to -inf). */
static int lane_blocked(const struct pc_packet* p, int k) {
    return p->pku[W_TFAR * 16 + k] == 0xFF800000u;
}

/* Traces rows of a width x height image, one ray per pixel centre from the origin, in
 * packets of tile_w x tile_h pixels (tile_w * tile_h == 16; tile_h divides band_rows), and
 * writes their pixels of t (+inf on a miss), prim (-1), u, v (0): each array holds the
 * whole image, row-major. The rows come in bands of band_rows from *next_row on, which the
 * threads calling this at once share (taken atomically), up to row1. query_flags is
 * RTCIntersectArguments.flags (RTC_RAY_QUERY_FLAG_COHERENT is 1 << 16). scratch holds
 * 4 * width floats, one array per thread. With a mask (width x height words), only the
 * pixels whose word has a bit of mask_bits set are traced, the others' lanes masked off in
 * the same packets (a packet with none is not traced) and their items left as they were:
 * the primary trace of just those pixels, by the same packets, which bench/shadows.py sets
 * against the shadow rays of the same pixels. Returns the number of rays traced, or a
 * negative number on bad arguments. */
long pc_trace_primary(pc_intersect16_fn intersect16, void* scene, const struct pc_camera* cam,
                      int width, int height, int* next_row, int row1, int band_rows,
                      int tile_w, int tile_h, unsigned int query_flags, float* scratch,
                      const unsigned int* mask, unsigned int mask_bits, float* t, int* prim,
                      float* u, float* v) {
    struct pc_packet packet;
    float* pk;
    int* valid;
    float ys[4 * 16];
    float ux = cam->up[0], uy = cam->up[1], uz = cam->up[2];
    double h = cam->tan_half_fov;
    long traced = 0;
    int band0, band1, ty, tx, r, c, k;

    if (tile_w <= 0 || tile_h <= 0 || tile_w * tile_h != 16 || width <= 0 || height <= 0 ||
        row1 > height || band_rows <= 0 || band_rows % tile_h)
        return -1;
    packet_init(&packet, query_flags);
    pk = packet.pk;
    valid = packet.valid;
    column_terms(cam, width, height, scratch);

    while (next_band(next_row, band_rows, row1, &band0, &band1)) {
        for (ty = band0; ty < band1; ty += tile_h) {
            for (r = 0; r < tile_h; r++) {
                float y = pixel_y(ty + r, height, h);
                ys[4 * r] = y * y;
                ys[4 * r + 1] = y * ux;
                ys[4 * r + 2] = y * uy;
                ys[4 * r + 3] = y * uz;
            }
            for (tx = 0; tx < width; tx += tile_w) {
                int lanes = 0;
                k = 0;
                for (r = 0; r < tile_h; r++) {
                    const float* yr = ys + 4 * r;
                    int row_ok = ty + r < band1;
                    for (c = 0; c < tile_w; c++, k++) {
                        const float* xc = scratch + 4 * (tx + c < width ? tx + c : width - 1);
                        float inv = 1.0f / __builtin_sqrtf(xc[0] + yr[0]);
                        lane_ray(pk, k, (xc[1] + yr[1]) * inv, (xc[2] + yr[2]) * inv,
                                 (xc[3] + yr[3]) * inv);
                        if (row_ok && tx + c < width &&
                            (!mask || mask[(long)(ty + r) * width + tx + c] & mask_bits)) {
                            valid[k] = -1;
                            lanes++;
                        } else {
                            valid[k] = 0;
                        }
                    }
                }
                if (!lanes) continue;
                intersect16(valid, scene, pk, &packet.args);
                traced += lanes;
                k = 0;
                for (r = 0; r < tile_h; r++) {
                    long row = (long)(ty + r) * width;
                    for (c = 0; c < tile_w; c++, k++) {
                        if (valid[k]) store_hit(pk, k, row + tx + c, t, prim, u, v);
                    }
                }
            }
        }
    }
    return traced;
}

/* The directions alone, for rows [row0, row1) into dirs (n x 3, row-major), by the same
 * arithmetic as pc_trace_primary: lets the Python side check the ray generation against
 * CameraFrame.directions bit for bit. scratch holds 4 * width floats. */
void pc_directions(const struct pc_camera* cam, int width, int height, int row0, int row1,
                   float* scratch, float* dirs) {
    double h = cam->tan_half_fov;
    int i, j;
    column_terms(cam, width, height, scratch);
    for (j = row0; j < row1; j++) {
        float y = pixel_y(j, height, h);
        float yy = y * y, yx = y * cam->up[0], yy_ = y * cam->up[1], yz = y * cam->up[2];
        for (i = 0; i < width; i++) {
            const float* xc = scratch + 4 * i;
            float* d = dirs + 3 * ((long)(j - row0) * width + i);
            float inv = 1.0f / __builtin_sqrtf(xc[0] + yy);
            d[0] = (xc[1] + yx) * inv;
            d[1] = (xc[2] + yy_) * inv;
            d[2] = (xc[3] + yz) * inv;
        }
    }
}

/* Sub-pixel samples: the positions of phongcast.samples.SamplePattern (sample j of a pixel in
 * stratum (j mod k, j div k), jittered by a counter-based hash of (pixel, j) keyed by the
 * seed), the rays of CameraFrame.directions_at, bit for bit. */

/* samples._mix: the "lowbias32" finalizer; unsigned arithmetic wraps as NumPy's uint32. */
static unsigned int mix32(unsigned int z) {
    z ^= z >> 16;
    z *= 0x7FEB352Du;
    z ^= z >> 15;
    z *= 0x846CA68Bu;
    return z ^ (z >> 16);
}

/* samples._unit: the top 24 bits as a float in [0, 1), exactly. */
static float unit24(unsigned int z) { return (float)(z >> 8) * (1.0f / 16777216.0f); }

/* A walk over the samples of a list of pixels, pixel-major: sample j of pixels[i], with
 * what depends on the pixel alone (its column and row, its own hash) worked out once. */
struct pc_samples {
    const long* pixels;
    int width;
    int k;
    unsigned int seed;
    long i;     /* the pixel's place in the list */
    int jx, jy; /* its stratum: the sample is j = jy k + jx */
    double px, py;
    unsigned int own; /* samples.jitter's hash of the pixel */
};

/* Starts the walk at sample 0 of pixels[i]. */
static void samples_at(struct pc_samples* w, long i) {
    long pixel = w->pixels[i];
    w->i = i;
    w->jx = w->jy = 0;
    w->px = (double)(pixel % w->width);
    w->py = (double)(pixel / w->width);
    w->own = mix32((unsigned int)pixel ^ w->seed);
}

/* The next sample: the next stratum, or the next pixel's first. */
static void samples_next(struct pc_samples* w) {
    if (++w->jx < w->k) return;
    w->jx = 0;
    if (++w->jy < w->k) return;
    samples_at(w, w->i + 1);
}

/* A block of 16 samples in lanes: each one's pixel column and row and its offset in the
 * pixel in strata (j mod k + u, j div k + v). */
struct pc_block {
    double px[16], py[16], fx[16], fy[16];
};

/* The walk's next n (at most 16) samples into the block's first lanes, the spare lanes
 * repeating lane 0, the walk left on the sample after them (`more`: there is one). */
static void walk_block(struct pc_samples* w, int n, int more, struct pc_block* b) {
    int lane;
    for (lane = 0; lane < 16; lane++) {
        int from = lane < n ? lane : 0;
        if (lane < n) {
            unsigned int z = mix32(w->own + (unsigned int)(w->jy * w->k + w->jx) * 0x9E3779B9u);
            b->px[lane] = w->px;
            b->py[lane] = w->py;
            /* one sample (k = 1) is the pixel centre: px + 0.5 / 1 */
            b->fx[lane] = w->k == 1 ? 0.5 : (double)w->jx + (double)unit24(z);
            b->fy[lane] = w->k == 1 ? 0.5 : (double)w->jy + (double)unit24(mix32(z ^ w->seed));
            if (lane + 1 < n || more) samples_next(w);
        } else {
            b->px[lane] = b->px[from];
            b->py[lane] = b->py[from];
            b->fx[lane] = b->fx[from];
            b->fy[lane] = b->fy[from];
        }
    }
}

/* The block's positions in pixel units, in double as SamplePattern.positions: px + f / k;
 * then the unit directions through them as CameraFrame.directions_at, per lane
 * ((f + x r) + y u) * (1 / sqrt((1 + x x) + y y)) in float, x and y on the image plane.
 * Lane by lane over arrays: the compiler vectorizes the divisions and the square root. */
static void block_rays(const struct pc_camera* cam, int width, int height, int k,
                       const struct pc_block* b, double* x, double* y, float* dx, float* dy,
                       float* dz) {
    double kd = (double)k, h = cam->tan_half_fov;
    int lane;
    for (lane = 0; lane < 16; lane++) {
        float xi, yi, inv;
        x[lane] = b->px[lane] + b->fx[lane] / kd;
        y[lane] = b->py[lane] + b->fy[lane] / kd;
        xi = image_x(x[lane], width, height, h);
        yi = image_y(y[lane], height, h);
        inv = 1.0f / __builtin_sqrtf((1.0f + xi * xi) + yi * yi);
        dx[lane] = ((cam->forward[0] + xi * cam->right[0]) + yi * cam->up[0]) * inv;
        dy[lane] = ((cam->forward[1] + xi * cam->right[1]) + yi * cam->up[1]) * inv;
        dz[lane] = ((cam->forward[2] + xi * cam->right[2]) + yi * cam->up[2]) * inv;
    }
}

static void walk_start(struct pc_samples* w, const long* pixels, int width, int k,
                       unsigned int seed, long i) {
    w->pixels = pixels;
    w->width = width;
    w->k = k;
    w->seed = seed;
    samples_at(w, i);
}

/* Traces the k x k samples of each of pixels[0..count) (flat indices into a width x height
 * image), pixel-major: sample j of pixels[i] is item i k k + j of t (+inf on a miss), prim
 * (-1), u, v (0). The pixels come in chunks of `chunk` from *next_pixel on, which the threads
 * calling this at once share (taken atomically); the samples go 16 consecutive ones to a
 * packet (one pixel's 16 at k = 4: coherent rays), and with chunk k k a multiple of 16 every
 * packet holds the same samples whichever thread traces it. Returns the number of rays
 * traced, or a negative number on bad arguments. */
long pc_trace_samples(pc_intersect16_fn intersect16, void* scene, const struct pc_camera* cam,
                      int width, int height, const long* pixels, int count, int k,
                      unsigned int seed, int* next_pixel, int chunk, unsigned int query_flags,
                      float* t, int* prim, float* u, float* v) {
    struct pc_packet packet;
    float* pk;
    int* valid;
    struct pc_samples walk;
    struct pc_block block;
    double x[16], y[16];
    long per = (long)k * k, traced = 0, s, s1;
    int p0, lane;

    if (width <= 0 || height <= 0 || count < 0 || k <= 0 || chunk <= 0) return -1;
    packet_init(&packet, query_flags);
    pk = packet.pk;
    valid = packet.valid;
    while ((p0 = grab(next_pixel, chunk)) < count) {
        s1 = (long)(p0 + chunk < count ? p0 + chunk : count) * per;
        walk_start(&walk, pixels, width, k, seed, p0);
        for (s = (long)p0 * per; s < s1; s += 16) {
            int lanes = s1 - s < 16 ? (int)(s1 - s) : 16;
            walk_block(&walk, lanes, s + 16 < s1, &block);
            block_rays(cam, width, height, k, &block, x, y, pk + W_DIR_X * 16,
                       pk + W_DIR_Y * 16, pk + W_DIR_Z * 16);
            for (lane = 0; lane < 16; lane++) {
                lane_open(pk, lane);
                valid[lane] = lane < lanes ? -1 : 0;
            }
            intersect16(valid, scene, pk, &packet.args);
            for (lane = 0; lane < lanes; lane++) store_hit(pk, lane, s + lane, t, prim, u, v);
            traced += lanes;
        }
    }
    return traced;
}

/* The positions (x, y, count k k each) and directions (count k k x 3) of the samples
 * pc_trace_samples traces, by the same arithmetic: lets the Python side check them against
 * SamplePattern.positions and CameraFrame.directions_at bit for bit. */
void pc_sample_rays(const struct pc_camera* cam, int width, int height, const long* pixels,
                    int count, int k, unsigned int seed, double* x, double* y, float* dirs) {
    struct pc_samples walk;
    struct pc_block block;
    double bx[16], by[16];
    float d[3][16];
    long n = (long)count * k * k, s;
    int lane;
    if (count <= 0) return;
    walk_start(&walk, pixels, width, k, seed, 0);
    for (s = 0; s < n; s += 16) {
        int lanes = n - s < 16 ? (int)(n - s) : 16;
        walk_block(&walk, lanes, s + 16 < n, &block);
        block_rays(cam, width, height, k, &block, bx, by, d[0], d[1], d[2]);
        for (lane = 0; lane < lanes; lane++) {
            x[s + lane] = bx[lane];
            y[s + lane] = by[lane];
            dirs[3 * (s + lane)] = d[0][lane];
            dirs[3 * (s + lane) + 1] = d[1][lane];
            dirs[3 * (s + lane) + 2] = d[2][lane];
        }
    }
}

typedef void (*pc_occluded16_fn)(const int* valid, void* scene, void* ray, void* args);

/* Traces the packet's first `lanes` rays through rtcOccluded16, the other lanes copies of
 * the first, masked off; lane_blocked then tells each one's answer. */
static void occlude_lanes(pc_occluded16_fn occluded16, void* scene, struct pc_packet* p,
                          int lanes) {
    int k, w;
    for (k = 0; k < 16; k++) {
        p->valid[k] = k < lanes ? -1 : 0;
        if (k >= lanes)
            for (w = 0; w <= W_TFAR; w++) p->pk[w * 16 + k] = p->pk[w * 16];
    }
    occluded16(p->valid, scene, p->pk, &p->args);
}

/* Occlusion of n rays given as arrays (origins and directions n x 3, row-major; tfar n; tnear
 * 0), 16 at a time through rtcOccluded16 with query_flags (incoherent rays: 0). Writes
 * blocked[i] = 1 where something lies between tnear and tfar, else 0. Returns n, or a
 * negative number on bad arguments. The caller's threads each make their own calls. What
 * the start's self-check compares with embreex's occlusion query (the renders' shadow rays
 * go through pc_trace_shadows, by the same occlude_lanes). */
long pc_occluded(pc_occluded16_fn occluded16, void* scene, long n, const float* origins,
                 const float* directions, const float* tfar, unsigned int query_flags,
                 unsigned char* blocked) {
    struct pc_packet packet;
    long i0;
    int k, w;

    if (n < 0) return -1;
    packet_init(&packet, query_flags);
    for (i0 = 0; i0 < n; i0 += 16) {
        int lanes = n - i0 < 16 ? (int)(n - i0) : 16;
        for (k = 0; k < lanes; k++) {
            for (w = 0; w < 3; w++) {
                packet.pk[(W_ORG_X + w) * 16 + k] = origins[3 * (i0 + k) + w];
                packet.pk[(W_DIR_X + w) * 16 + k] = directions[3 * (i0 + k) + w];
            }
            packet.pk[W_TFAR * 16 + k] = tfar[i0 + k];
        }
        occlude_lanes(occluded16, scene, &packet, lanes);
        for (k = 0; k < lanes; k++) blocked[i0 + k] = (unsigned char)lane_blocked(&packet, k);
    }
    return n;
}

/* ---- Shadow rays aimed from the hit buffer (phongcast.shadows; docs/lighting.md) ---------
 *
 * Every float operation below is phongcast.shadows' NumPy rule in float32, in NumPy's order
 * (reference.hit_surface, incident_light, shadows.offset_ray_origin, _rays_to): a ray is
 * aimed where that rule aims one, from the same origin, with the same direction and length
 * (the tests hold the two to the same bits). Two operations may round otherwise, only where
 * a decision is at float32 rounding anyway: (d / range)^4 is squared twice here, NumPy's
 * pow there; a directional light's n.l is summed in order here, by BLAS there. The
 * divisions and square roots of each pixel run over a chunk's pixels as loops over arrays
 * without branches, which the compiler vectorizes (a triangle's once per run of its pixels);
 * rays are then gathered 16 to a packet. */

#define PC_LIGHT_DIRECTIONAL 0
#define PC_LIGHT_POINT 1
#define PC_LIGHT_SPOT 2

/* Pixels whose surfaces are rebuilt at a time, before every light's rays are aimed from
 * them: PC_CHUNK_ROWS rows (the tile's) by PC_CHUNK_COLUMNS columns, taken tile by tile, so
 * that the rays of one packet leave a few neighbouring pixels. */
#define PC_CHUNK_ROWS 4
#define PC_CHUNK_COLUMNS 64
#define PC_CHUNK (PC_CHUNK_ROWS * PC_CHUNK_COLUMNS)

/* shadows.py's constants: Wachter and Binder's ORIGIN, FLOAT_SCALE, INT_SCALE; the
 * triangle's TRIANGLE_SCALE; keep = 1 - SHORT_OF_LIGHT; model.DISTANCE_FLOOR. */
struct pc_shadow_rule {
    float origin;
    float float_scale;
    float int_scale;
    float triangle_scale;
    float keep;
    float distance_floor;
};

/* One shadow-casting light, its fields rounded to float32 as shadows.py rounds the light
 * table's row; its visibility bit is `bit` of word `word` of each pixel (visibility.py);
 * slack shortens a ray to a point or spot light (shadows.py's _slack). */
struct pc_light {
    int kind;
    unsigned int word;
    unsigned int bit;
    float position[3];
    float direction[3];
    float intensity;
    float inv_range;
    float cos_outer;
    float inv_cone_width;
    float slack;
};

/* The geometry (float32 positions and unit vertex normals V x 3, int32 faces F x 3) and the
 * hit buffer (prim, u, v of width x height pixels, row-major). The positions are Embree's
 * buffer (phongcast.embree.NativeScene), padded past the last vertex: gather_chunk reads a
 * vertex's x, y, z 16 bytes at a time. */
struct pc_shadow_scene {
    const float* positions;
    const float* normals;
    const int* faces;
    const int* prim;
    const float* u;
    const float* v;
    int width;
    int height;
};

/* The hit pixels of a chunk, structure of arrays: position, unit shading normal turned to
 * the viewer, unit geometric normal, the ray origins in front of and behind the triangle.
 * From gather_chunk to finish_chunk, pixel by pixel, 4 floats each (whole vectors stored at
 * once): the position, the blended vertex normals, e1 x e2, and the unit geometric normal
 * with the triangle's span last. */
struct pc_chunk {
    int count;
    long pixel[PC_CHUNK];
    float p[3][PC_CHUNK];
    float n[3][PC_CHUNK];
    float ng[3][PC_CHUNK];
    float front[3][PC_CHUNK];
    float back[3][PC_CHUNK];
    float raw_p[PC_CHUNK][4];
    float raw_n[PC_CHUNK][4];
    float raw_ng[PC_CHUNK][4];
    float raw_unit[PC_CHUNK][4];
};

/* One light's rays from a chunk's pixels: needed or not, origin, direction, length. */
struct pc_aimed {
    int need[PC_CHUNK];
    float origin[3][PC_CHUNK];
    float l[3][PC_CHUNK];
    float tfar[PC_CHUNK];
};

static float clamp01(float x) { return x < 0.0f ? 0.0f : (x > 1.0f ? 1.0f : x); }

/* Wachter and Binder's offset of one float32 coordinate p along the normal's component n,
 * then `step` (TRIANGLE_SCALE times the triangle's span) more along it
 * (shadows.offset_ray_origin). */
static float offset_coordinate(const struct pc_shadow_rule* rule, float p, float n, float step) {
    union pc_bits b;
    int steps = (int)(rule->int_scale * n);
    float near_zero = p + rule->float_scale * n;
    b.f = p;
    /* a negative float's magnitude grows with its bits: towards +n means fewer bits */
    b.u = (unsigned int)((int)b.u + (p < 0.0f ? -steps : steps));
    return (__builtin_fabsf(p) < rule->origin ? near_zero : b.f) + n * step;
}

/* The origins of n points p along unit normals (n x 3 each) by shadows.offset_ray_origin's
 * rule, with the triangle term where span (n) is given: lets the Python side check this
 * arithmetic against its own bit for bit. */
void pc_offset_origins(const struct pc_shadow_rule* rule, long n, const float* p,
                       const float* normals, const float* span, float* out) {
    long i;
    int c;
    for (i = 0; i < n; i++)
        for (c = 0; c < 3; c++) {
            float o = offset_coordinate(rule, p[3 * i + c], normals[3 * i + c], 0.0f);
            /* without a span, no triangle term at all (not even + 0, which turns -0 into 0) */
            out[3 * i + c] = span ? o + normals[3 * i + c] * (rule->triangle_scale * span[i]) : o;
        }
}

/* A point or vector as 4 floats, x, y, z and one unused: + - * on it are the float
 * operations on each coordinate, done at once (the same roundings as coordinate by coordinate;
 * FMA stays off). With it trace_shadows took 5% less for one light (27.9 against 29.5 ms
 * on one thread, 81,922 triangles; 59.6 against 62.2 on 1.3M: docs/lighting.md's notes). */
typedef float pc_v4 __attribute__((vector_size(16)));

static pc_v4 splat(float x) { return (pc_v4){x, x, x, x}; }

/* x, y, z at p and the float after it (a padded buffer's) */
static pc_v4 load4(const float* p) {
    pc_v4 r;
    __builtin_memcpy(&r, p, sizeof r);
    return r;
}

/* x, y, z at p, 0 after them */
static pc_v4 load3(const float* p) { return (pc_v4){p[0], p[1], p[2], 0.0f}; }

/* The hit pixels of rows [row0, row1) and columns [col0, col1), tile by tile, with what
 * their triangles give: the position from the barycentrics, the blended vertex normals,
 * the geometric normal e1 x e2 and normalized, the triangle's span (reference.hit_surface
 * and normalize in float32). What depends on the triangle alone (its corners and vertex
 * normals, e1 x e2, its unit vector, the span) is kept from the pixel before while the
 * triangle is the same one, as neighbouring pixels' mostly are (a floor's every pixel): the
 * same operations on the same floats, done once. */
static void gather_chunk(const struct pc_shadow_scene* s, int row0, int row1, int col0,
                         int col1, struct pc_chunk* c) {
    int tx, r, x, i, j = 0, last = -1;
    pc_v4 p0 = splat(0.0f), p1 = p0, p2 = p0, n0 = p0, n1 = p0, n2 = p0, ng = p0, unit = p0;
    for (tx = col0; tx < col1; tx += 4)
        for (r = row0; r < row1; r++)
            for (x = tx; x < tx + 4 && x < col1; x++) {
                long pixel = (long)r * s->width + x;
                int prim = s->prim[pixel];
                pc_v4 u, v, w, p, n;
                if (prim < 0) continue;
                if (prim != last) {
                    const int* f = s->faces + 3L * prim;
                    pc_v4 e1, e2;
                    float g, span = 0.0f;
                    p0 = load4(s->positions + 3L * f[0]);
                    p1 = load4(s->positions + 3L * f[1]);
                    p2 = load4(s->positions + 3L * f[2]);
                    n0 = load3(s->normals + 3L * f[0]);
                    n1 = load3(s->normals + 3L * f[1]);
                    n2 = load3(s->normals + 3L * f[2]);
                    e1 = p1 - p0;
                    e2 = p2 - p0;
                    /* np.cross's order: y z - z y, z x - x z, x y - y x */
                    ng = __builtin_shufflevector(e1, e1, 1, 2, 0, 3) *
                             __builtin_shufflevector(e2, e2, 2, 0, 1, 3) -
                         __builtin_shufflevector(e1, e1, 2, 0, 1, 3) *
                             __builtin_shufflevector(e2, e2, 1, 2, 0, 3);
                    for (i = 0; i < 3; i++) {
                        float a = __builtin_fabsf(e1[i]), b = __builtin_fabsf(e2[i]);
                        a = a > b ? a : b;
                        span = span > a ? span : a;
                    }
                    /* the unit geometric normal, 0 for a degenerate triangle */
                    g = __builtin_sqrtf((ng[0] * ng[0] + ng[1] * ng[1]) + ng[2] * ng[2]);
                    unit = g > 0.0f ? ng / splat(g) : splat(0.0f);
                    unit[3] = span;
                    last = prim;
                }
                u = splat(s->u[pixel]);
                v = splat(s->v[pixel]);
                w = (splat(1.0f) - u) - v;
                p = (w * p0 + u * p1) + v * p2;
                n = (w * n0 + u * n1) + v * n2;
                __builtin_memcpy(c->raw_p[j], &p, sizeof p);
                __builtin_memcpy(c->raw_n[j], &n, sizeof n);
                __builtin_memcpy(c->raw_ng[j], &ng, sizeof ng);
                __builtin_memcpy(c->raw_unit[j], &unit, sizeof unit);
                c->pixel[j++] = pixel;
            }
    c->count = j;
}

/* The rest of the surface, the divisions a pixel has: the shading normal normalized (the
 * geometric one where the vertex normals cancel) and turned to the viewer, the two origins
 * (reference.normalize, interpolate_normal, face_forward; shadows.offset_ray_origin). */
static void finish_chunk(const struct pc_shadow_rule* rule, struct pc_chunk* c) {
    int j;
    for (j = 0; j < c->count; j++) {
        float px = c->raw_p[j][0], py = c->raw_p[j][1], pz = c->raw_p[j][2];
        float gx = c->raw_ng[j][0], gy = c->raw_ng[j][1], gz = c->raw_ng[j][2];
        float nx = c->raw_n[j][0], ny = c->raw_n[j][1], nz = c->raw_n[j][2];
        float ux = c->raw_unit[j][0], uy = c->raw_unit[j][1], uz = c->raw_unit[j][2];
        float view_length = __builtin_sqrtf((px * px + py * py) + pz * pz);
        float length = __builtin_sqrtf((nx * nx + ny * ny) + nz * nz);
        float vx, vy, vz, flip, step;
        int cancelled = length <= 0.0f;
        /* the unit view vector -p / |p| (the eye is the origin), 0 for a zero vector */
        vx = view_length > 0.0f ? -px / view_length : 0.0f;
        vy = view_length > 0.0f ? -py / view_length : 0.0f;
        vz = view_length > 0.0f ? -pz / view_length : 0.0f;
        /* two-sided: the shading normal turned to the viewer as the raw normal says */
        flip = (gx * vx + gy * vy) + gz * vz < 0.0f ? -1.0f : 1.0f;
        c->n[0][j] = flip * (cancelled ? ux : nx / length);
        c->n[1][j] = flip * (cancelled ? uy : ny / length);
        c->n[2][j] = flip * (cancelled ? uz : nz / length);
        c->ng[0][j] = ux;
        c->ng[1][j] = uy;
        c->ng[2][j] = uz;
        c->p[0][j] = px;
        c->p[1][j] = py;
        c->p[2][j] = pz;
        step = rule->triangle_scale * c->raw_unit[j][3];
        c->front[0][j] = offset_coordinate(rule, px, ux, step);
        c->front[1][j] = offset_coordinate(rule, py, uy, step);
        c->front[2][j] = offset_coordinate(rule, pz, uz, step);
        c->back[0][j] = offset_coordinate(rule, px, -ux, step);
        c->back[1][j] = offset_coordinate(rule, py, -uy, step);
        c->back[2][j] = offset_coordinate(rule, pz, -uz, step);
    }
}

/* Pixel j's ray in `a`: from its offset origin on the side `back` of its triangle's plane,
 * along (x, y, z), to tfar, needed or not. */
static void put_ray(const struct pc_chunk* c, int j, int back, float x, float y, float z,
                    float tfar, int need, struct pc_aimed* a) {
    a->need[j] = need;
    a->origin[0][j] = back ? c->back[0][j] : c->front[0][j];
    a->origin[1][j] = back ? c->back[1][j] : c->front[1][j];
    a->origin[2][j] = back ? c->back[2][j] : c->front[2][j];
    a->l[0][j] = x;
    a->l[1][j] = y;
    a->l[2][j] = z;
    a->tfar[j] = tfar;
}

/* Where the light adds anything (att > 0 and n.l > 0: reference.incident_light in
 * float32), the ray towards it: from the origin on the side of the triangle's plane the
 * light is on, along l, to infinity or to just short of the light (shadows._rays_to). */
static void aim(const struct pc_light* light, const struct pc_shadow_rule* rule,
                const struct pc_chunk* c, struct pc_aimed* a) {
    const float lx = light->position[0], ly = light->position[1], lz = light->position[2];
    const float dx = light->direction[0], dy = light->direction[1], dz = light->direction[2];
    int j;
    if (light->kind == PC_LIGHT_DIRECTIONAL) {
        for (j = 0; j < c->count; j++) {
            float n_dot_l = (c->n[0][j] * -dx + c->n[1][j] * -dy) + c->n[2][j] * -dz;
            int back = (c->ng[0][j] * -dx + c->ng[1][j] * -dy) + c->ng[2][j] * -dz < 0.0f;
            put_ray(c, j, back, -dx, -dy, -dz, infinity(),
                    light->intensity > 0.0f && n_dot_l > 0.0f, a);
        }
        return;
    }
    for (j = 0; j < c->count; j++) {
        float tx = lx - c->p[0][j], ty = ly - c->p[1][j], tz = lz - c->p[2][j];
        float d = __builtin_sqrtf((tx * tx + ty * ty) + tz * tz);
        float x, y, z, q, window, att, cone, n_dot_l, ox, oy, oz, t;
        int back;
        d = d < rule->distance_floor ? rule->distance_floor : d;
        x = tx / d;
        y = ty / d;
        z = tz / d;
        q = d * light->inv_range;
        window = clamp01(1.0f - (q * q) * (q * q));
        att = (light->intensity * (window * window)) * (1.0f / (d * d));
        cone = clamp01(((dx * -x + dy * -y) + dz * -z - light->cos_outer) * light->inv_cone_width);
        att = light->kind == PC_LIGHT_SPOT ? att * (cone * cone) : att;
        n_dot_l = (c->n[0][j] * x + c->n[1][j] * y) + c->n[2][j] * z;
        back = (c->ng[0][j] * x + c->ng[1][j] * y) + c->ng[2][j] * z < 0.0f;
        ox = back ? c->back[0][j] : c->front[0][j];
        oy = back ? c->back[1][j] : c->front[1][j];
        oz = back ? c->back[2][j] : c->front[2][j];
        t = __builtin_sqrtf(((lx - ox) * (lx - ox) + (ly - oy) * (ly - oy)) + (lz - oz) * (lz - oz));
        t = t * rule->keep - light->slack;
        put_ray(c, j, back, x, y, z, t < 0.0f ? 0.0f : t, att > 0.0f && n_dot_l > 0.0f, a);
    }
}

/* Traces the packet's first `lanes` rays and records them in the visibility of `light`:
 * traced where a ray went, bits cleared where it was blocked. */
static void fire(pc_occluded16_fn occluded16, void* scene, struct pc_packet* p,
                 const long* pixels, int lanes, const struct pc_light* light, long image,
                 unsigned int* bits, unsigned int* traced) {
    unsigned int* word_bits = bits + (long)light->word * image;
    unsigned int* word_traced = traced + (long)light->word * image;
    int k;
    occlude_lanes(occluded16, scene, p, lanes);
    for (k = 0; k < lanes; k++) {
        word_traced[pixels[k]] |= light->bit;
        if (lane_blocked(p, k)) word_bits[pixels[k]] &= ~light->bit;
    }
}

/* Whether the 16 pixels from j on all need their rays. */
static int all_needed(const struct pc_aimed* a, int j) {
    int k, all = 1;
    for (k = 0; k < 16; k++) all &= a->need[j + k];
    return all;
}

/* The needed rays of `a`, 16 to a packet in the chunk's order; returns how many. Where an
 * empty packet's 16 rays are the next 16 pixels' (a lit floor's, mostly), each of their
 * rows is copied whole: the same packet as ray by ray. */
static long trace_aimed(pc_occluded16_fn occluded16, void* scene, struct pc_packet* p,
                        const struct pc_chunk* c, const struct pc_aimed* a,
                        const struct pc_light* light, long image, unsigned int* bits,
                        unsigned int* traced) {
    long pixels[16], rays = 0;
    int j, k, lanes = 0;
    for (j = 0; j < c->count; j++) {
        if (lanes == 0 && j + 16 <= c->count && all_needed(a, j)) {
            for (k = 0; k < 3; k++) {
                __builtin_memcpy(p->pk + (W_ORG_X + k) * 16, a->origin[k] + j, 16 * sizeof(float));
                __builtin_memcpy(p->pk + (W_DIR_X + k) * 16, a->l[k] + j, 16 * sizeof(float));
            }
            __builtin_memcpy(p->pk + W_TFAR * 16, a->tfar + j, 16 * sizeof(float));
            fire(occluded16, scene, p, c->pixel + j, 16, light, image, bits, traced);
            rays += 16;
            j += 15;
            continue;
        }
        if (!a->need[j]) continue;
        for (k = 0; k < 3; k++) {
            p->pk[(W_ORG_X + k) * 16 + lanes] = a->origin[k][j];
            p->pk[(W_DIR_X + k) * 16 + lanes] = a->l[k][j];
        }
        p->pk[W_TFAR * 16 + lanes] = a->tfar[j];
        pixels[lanes++] = c->pixel[j];
        if (lanes == 16) {
            fire(occluded16, scene, p, pixels, lanes, light, image, bits, traced);
            rays += lanes;
            lanes = 0;
        }
    }
    if (lanes) fire(occluded16, scene, p, pixels, lanes, light, image, bits, traced);
    return rays + lanes;
}

/* The occlusion rays of `count` lights at every hit pixel they could light, into the
 * visibility planes bits and traced (words x width * height uint32 each, as visibility.py
 * lays them out; bits start at 1, traced at 0). The rows come in bands of band_rows from
 * *next_row on, shared by the threads calling this at once, as in pc_trace_primary; a
 * chunk's surfaces are rebuilt once for all lights. query_flags as in pc_occluded. Returns
 * the number of rays traced, or a negative number on bad arguments. */
long pc_trace_shadows(pc_occluded16_fn occluded16, void* scene, const struct pc_shadow_scene* s,
                      const struct pc_light* lights, int count, const struct pc_shadow_rule* rule,
                      int* next_row, int band_rows, unsigned int query_flags, unsigned int* bits,
                      unsigned int* traced) {
    struct pc_packet packet;
    struct pc_chunk chunk;
    struct pc_aimed aimed;
    long image = (long)s->width * s->height, rays = 0;
    int band0, band1, row0, col0, i;

    if (count < 0 || s->width <= 0 || s->height <= 0 || band_rows <= 0) return -1;
    packet_init(&packet, query_flags);
    while (next_band(next_row, band_rows, s->height, &band0, &band1)) {
        for (row0 = band0; row0 < band1; row0 += PC_CHUNK_ROWS) {
            int row1 = row0 + PC_CHUNK_ROWS < band1 ? row0 + PC_CHUNK_ROWS : band1;
            for (col0 = 0; col0 < s->width; col0 += PC_CHUNK_COLUMNS) {
                int col1 = col0 + PC_CHUNK_COLUMNS < s->width ? col0 + PC_CHUNK_COLUMNS : s->width;
                gather_chunk(s, row0, row1, col0, col1, &chunk);
                finish_chunk(rule, &chunk);
                for (i = 0; i < count; i++) {
                    aim(lights + i, rule, &chunk, &aimed);
                    rays += trace_aimed(occluded16, scene, &packet, &chunk, &aimed, lights + i,
                                        image, bits, traced);
                }
            }
        }
    }
    return rays;
}

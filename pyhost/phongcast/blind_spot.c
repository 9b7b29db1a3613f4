/* blind_spot.c: which triangles the float32 kernels' blind-spot tests can fire on, for which
 * lights, and (auto) which are large, for phongcast.blind_spot (whose docstring derives the rule and docs/lighting.md
 * explains it). Built into the same library as embree_packets.c (it needs nothing of Embree)
 * and called through ctypes, which releases the GIL: Python threads mark ranges of triangles
 * side by side. In float64, in the order of operations the derivation writes them; no libc.
 */

/* A light as the rule sees it (blind_spot.py computes the light's part): for a point or spot
 * light its position (float32's value, in float64), size = SPARE |L|, near = 5 size / (B -
 * 4 sqrt 3) (d at least near cannot be in the near case); for a directional one (directional
 * 1) the unit vector l towards it in `position`; and its bits in a triangle's word. */
struct pc_blind_light {
    double position[3];
    double size;
    double near;
    unsigned bits;
    int directional;
};

/* The slopes as reciprocals: 1 / B (B = BLIND_SPOT_SLOPE / u) and 1 / G (G = GRAZING_SLOPE /
 * u), powers of two, so that x * (1 / B) is x / B exactly; 4 SPARE; a directional light's
 * SPARE DIRECTIONAL_GRAZING_SLOPE and SPARE DIRECTIONAL_GRAZING_FLOOR; SPARE / LARGE_TRIANGLE
 * and the bit of a large triangle (0: none is looked for); whether point and spot lights
 * have n.l's band (auto). */
struct pc_blind_rule {
    double inv_slope_d;
    double inv_slope_h;
    double corner_scale;
    double sun_slope;
    double sun_floor;
    double large_ratio;
    unsigned large_bit;
    int point_band; /* point and spot lights' n.l band too (auto: clear_of_band) */
};

/* Plain minimum and maximum (minsd, maxsd), which may drop a NaN: a triangle or light with a
 * coordinate that is not finite is marked before any of them runs, and from finite float32
 * corners, normals and light nothing below overflows (|g| < 1e124), so no NaN arises. */
static double low_of(double a, double b) { return a < b ? a : b; }

static double high_of(double a, double b) { return a > b ? a : b; }

static double abs_of(double x) { return __builtin_fabs(x); }

/* Bernstein coefficients of a quadratic in barycentric weights: the pairs (i, j), i <= j */
static const int PAIR_I[6] = {0, 1, 2, 0, 0, 1};
static const int PAIR_J[6] = {0, 1, 2, 1, 2, 2};

/* What the rule needs of a triangle whatever the light: n_i.p_j, m = max |n_i| and 1 / m (0
 * where every normal is 0), the corners' |p_j|, their part of D / u (4 |p_j|, spared) and its
 * largest; the corners, for
 * the centroid and the radius about it, which only a triangle left undecided needs (centred
 * set once they are computed); finite: whether every coordinate is. */
struct corners {
    double p[3][3]; /* p[j][c]: corner j */
    double n[3][3]; /* n[i][c]: vertex normal i */
    double n_dot_p[3][3];
    double m, inv_m;
    double norm1[3];
    double corner[3];
    double largest;
    int finite;
    int centred;
    double centroid[3];
    double radius;
};

static void load_corners(const float* positions, const float* normals, const int* face,
                         double corner_scale, struct corners* k) {
    double longest = 0.0, zero = 0.0;
    int i, j, c;
    for (j = 0; j < 3; j++) {
        for (c = 0; c < 3; c++) {
            k->p[j][c] = positions[3 * (long)face[j] + c];
            k->n[j][c] = normals[3 * (long)face[j] + c];
            /* x - x is NaN where x is not finite */
            zero += (k->p[j][c] - k->p[j][c]) + (k->n[j][c] - k->n[j][c]);
        }
    }
    k->finite = zero == 0;
    /* max_i |n_i| as the square root of the largest square: sqrt rounds monotonically */
    for (i = 0; i < 3; i++) {
        longest = high_of(longest, k->n[i][0] * k->n[i][0] + k->n[i][1] * k->n[i][1] +
                                       k->n[i][2] * k->n[i][2]);
        for (j = 0; j < 3; j++)
            k->n_dot_p[i][j] = k->n[i][0] * k->p[j][0] + k->n[i][1] * k->p[j][1] +
                               k->n[i][2] * k->p[j][2];
    }
    k->m = __builtin_sqrt(longest);
    k->inv_m = k->m > 0 ? 1.0 / k->m : 0.0;
    k->largest = 0.0;
    for (j = 0; j < 3; j++) {
        k->norm1[j] = abs_of(k->p[j][0]) + abs_of(k->p[j][1]) + abs_of(k->p[j][2]);
        k->corner[j] = corner_scale * k->norm1[j];
        k->largest = high_of(k->largest, k->corner[j]);
    }
    k->centred = 0;
}

static void centre(struct corners* k) {
    double radius = 0.0;
    int j, c;
    for (c = 0; c < 3; c++) k->centroid[c] = (k->p[0][c] + k->p[1][c] + k->p[2][c]) / 3;
    for (j = 0; j < 3; j++) {
        double e0 = k->p[j][0] - k->centroid[0], e1 = k->p[j][1] - k->centroid[1],
               e2 = k->p[j][2] - k->centroid[2];
        radius = high_of(radius, e0 * e0 + e1 * e1 + e2 * e2);
    }
    k->radius = __builtin_sqrt(radius);
    k->centred = 1;
}

/* Whether every coefficient of sign g - slack / slope is positive: |h| > D / (slope u) on the
 * whole triangle, on the side `sign` says. */
static int above(const double g[6], const double slack[6], double inv_slope, double sign) {
    double least = sign * g[0] - slack[0] * inv_slope;
    int k;
    for (k = 1; k < 6; k++) least = low_of(least, sign * g[k] - slack[k] * inv_slope);
    return least > 0;
}

/* Whether a directional light's test can fire on the triangle: it fires where float32's |n.l|
 * < S kappa + F (kappa = 1 / |N|), which needs |N.l| < S + F |N| <= S + F m, m = max |n_i|
 * (|N| <= sum w_i |n_i|); N.l = sum w_i n_i.l is linear in the weights, so the corners' n_i.l
 * bound it on the whole triangle: clear where all of them lie beyond S + F m, on one side. */
static int sun_marked(const struct corners* k, const double* l,
                      const struct pc_blind_rule* rule) {
    double low, high, least;
    int i;
    if (!k->finite) return 1;
    least = rule->sun_slope + rule->sun_floor * k->m;
    low = high = k->n[0][0] * l[0] + k->n[0][1] * l[1] + k->n[0][2] * l[2];
    for (i = 1; i < 3; i++) {
        double x = k->n[i][0] * l[0] + k->n[i][1] * l[1] + k->n[i][2] * l[2];
        low = low_of(low, x);
        high = high_of(high, x);
    }
    return !(low > least || high < -least);
}

/* Whether a point or spot light's n.l stays out of the band where float32's rounding of n and
 * l alone exceeds n.l's share (n_dot_l_band of kernels/lights_at.h, the directional lights'
 * test): |n.l| < S kappa + F, kappa = 1 / |N|. n.l = g / (|N| d), g = N.(L - p), so the band
 * is |g| < d (S + F |N|) <= d_max (S + F m), d_max the farthest corner's distance (d is
 * convex) and m = max |n_i| (|N| <= m); |g| >= lowest m (lowest: g's bound over m): clear
 * where lowest m > d_max (S + F m), S and F spared, as sun_marked for a directional light. */
static int clear_of_band(const struct corners* k, const double* at, double lowest,
                         const struct pc_blind_rule* rule) {
    double far = 0.0, m = k->m;
    int j;
    if (!(lowest > 0) || !(m > 0)) return 0;
    for (j = 0; j < 3; j++) {
        double e0 = at[0] - k->p[j][0], e1 = at[1] - k->p[j][1], e2 = at[2] - k->p[j][2];
        far = high_of(far, e0 * e0 + e1 * e1 + e2 * e2);
    }
    return lowest * m > __builtin_sqrt(far) * (rule->sun_slope + rule->sun_floor * m);
}

/* Whether the test can fire on the triangle for the light: for a point or spot light first
 * with the corners' largest D (one bound a triangle), then, where that leaves it undecided,
 * with D's blend over the triangle. */
static int marked(struct corners* k, const struct pc_blind_light* light,
                  const struct pc_blind_rule* rule) {
    const double* at = light->position;
    double n_dot_l[3], g[6], low, high, lowest, largest;
    double slack[6], widest, to_centroid, nearest, t0, t1, t2;
    int i, c, clear_d;
    if (light->directional) return sun_marked(k, at, rule);
    if (!k->finite || light->size - light->size != 0) return 1;
    for (i = 0; i < 3; i++)
        n_dot_l[i] = k->n[i][0] * at[0] + k->n[i][1] * at[1] + k->n[i][2] * at[2];
    /* g's coefficients: (G_ij + G_ji) / 2 / max |n_i|, G_ij = n_i.(L - p_j) */
    for (c = 0; c < 6; c++) {
        int a = PAIR_I[c], b = PAIR_J[c];
        g[c] = 0.5 * ((n_dot_l[a] - k->n_dot_p[a][b]) + (n_dot_l[b] - k->n_dot_p[b][a])) *
               k->inv_m;
    }
    low = high = g[0];
    for (c = 1; c < 6; c++) {
        low = low_of(low, g[c]);
        high = high_of(high, g[c]);
    }
    lowest = low > 0 ? low : (high < 0 ? -high : 0.0); /* |h| at least */
    if (rule->point_band && !clear_of_band(k, at, lowest, rule)) return 1;
    largest = k->largest + light->size;
    if (lowest > largest * rule->inv_slope_h &&
        (lowest > largest * rule->inv_slope_d || lowest >= light->near))
        return 0;
    widest = 0.0;
    for (c = 0; c < 6; c++) {
        slack[c] = 0.5 * ((k->corner[PAIR_I[c]] + light->size) +
                          (k->corner[PAIR_J[c]] + light->size));
        widest = high_of(widest, slack[c]);
    }
    if (!(above(g, slack, rule->inv_slope_h, 1.0) || above(g, slack, rule->inv_slope_h, -1.0)))
        return 1;
    if (!k->centred) centre(k);
    t0 = at[0] - k->centroid[0];
    t1 = at[1] - k->centroid[1];
    t2 = at[2] - k->centroid[2];
    to_centroid = __builtin_sqrt(t0 * t0 + t1 * t1 + t2 * t2);
    nearest = high_of(lowest, to_centroid - k->radius); /* d at least */
    clear_d = above(g, slack, rule->inv_slope_d, 1.0) ||
              above(g, slack, rule->inv_slope_d, -1.0) || nearest >= light->near ||
              nearest >= widest * rule->inv_slope_d;
    return !clear_d;
}

/* Whether the triangle is large against its distance from the eye (the origin): the float32
 * blend of its corners rounds p by up to u (|p_0| + 2 sum_j w_j |p_j| + |p|) <= u (3 P + |p|)
 * (|.| the sum of the components' magnitudes, P = max_j |p_j|), which D takes as 4u |p|;
 * within LARGE_TRIANGLE times that where P <= q / (SPARE / LARGE_TRIANGLE) (blind_spot.py), q a
 * lower bound of |p| on the triangle: the least of s.p_j over the corners (s the signs of the
 * centroid's components: |p| >= s.p, linear), or |p|'s own length's lower bounds, the distance
 * to the triangle's plane and to the centroid less the radius. */
static int large(struct corners* k, const struct pc_blind_rule* rule) {
    double largest = 0.0, q, sign[3], e1[3], e2[3], ng[3], area2;
    int j, c;
    if (!k->finite) return 1;
    for (c = 0; c < 3; c++) /* the centroid's signs: of the corners' sum */
        sign[c] = k->p[0][c] + k->p[1][c] + k->p[2][c] < 0 ? -1.0 : 1.0;
    q = sign[0] * k->p[0][0] + sign[1] * k->p[0][1] + sign[2] * k->p[0][2];
    for (j = 0; j < 3; j++) {
        largest = high_of(largest, k->norm1[j]);
        q = low_of(q, sign[0] * k->p[j][0] + sign[1] * k->p[j][1] + sign[2] * k->p[j][2]);
    }
    largest *= rule->large_ratio;
    if (largest <= q) return 0; /* a small triangle: decided by the corners alone */
    if (!k->centred) centre(k);
    for (c = 0; c < 3; c++) {
        e1[c] = k->p[1][c] - k->p[0][c];
        e2[c] = k->p[2][c] - k->p[0][c];
    }
    ng[0] = e1[1] * e2[2] - e1[2] * e2[1];
    ng[1] = e1[2] * e2[0] - e1[0] * e2[2];
    ng[2] = e1[0] * e2[1] - e1[1] * e2[0];
    area2 = __builtin_sqrt(ng[0] * ng[0] + ng[1] * ng[1] + ng[2] * ng[2]);
    if (area2 > 0)
        q = high_of(q, abs_of(ng[0] * k->p[0][0] + ng[1] * k->p[0][1] + ng[2] * k->p[0][2]) /
                           area2);
    q = high_of(q, __builtin_sqrt(k->centroid[0] * k->centroid[0] +
                                  k->centroid[1] * k->centroid[1] +
                                  k->centroid[2] * k->centroid[2]) -
                       k->radius);
    return largest > q;
}

/* For each triangle f of [first, last) (faces: vertex indices into positions and normals,
 * each n x 3 row-major float32), out[f] = the OR of the bits of the `count` lights whose test
 * can fire on it, and rule->large_bit where it is large. */
void pc_blind_spot_marks(const float* positions, const float* normals, const int* faces,
                         long first, long last, const struct pc_blind_light* lights, int count,
                         const struct pc_blind_rule* rule, unsigned* out) {
    long f;
    int l;
    for (f = first; f < last; f++) {
        struct corners k;
        unsigned word = 0;
        load_corners(positions, normals, faces + 3 * f, rule->corner_scale, &k);
        for (l = 0; l < count; l++)
            if (marked(&k, lights + l, rule)) word |= lights[l].bits;
        if (rule->large_bit && large(&k, rule)) word |= rule->large_bit;
        out[f] = word;
    }
}

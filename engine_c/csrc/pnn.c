/* PNN action prediction (pnn.h). Golden model: engine_c/golden/pnn.py. */
#include "pnn.h"

#define SIGMA_CAP (1 << 26) /* sigma <= 1024.0 keeps 2 sigma^2 (Q32) < 2^54 */
#define NORM_BITS 46        /* posteriors: products scaled below 2^46 before * 2^16 */
#define EXP_ZERO_WHOLE 22   /* exp(-22) * 2^30 = 0.30: rounds to 0 */
#define MAX_SAMPLES (MIROSOT_N_ACTIONS * MIROSOT_PNN_MAX_PER_CLASS)

/* round(exp(-i) * 2^30), i = 0..21, and round(exp(-j/16) * 2^30), j = 0..15
 * (math.exp; the golden model holds the same integers). */
static const int64_t EXP_INT_Q30[EXP_ZERO_WHOLE] = {
    1073741824, 395007542, 145315154, 53458458, 19666268, 7234816, 2661540, 979126,
    360200, 132510, 48748, 17933, 6597, 2427, 893, 328, 121, 44, 16, 6, 2, 1,
};
static const int64_t EXP_SIXTEENTH_Q30[16] = {
    1073741824, 1008687096, 947573834, 890163238, 836230973, 785566300, 737971244, 693259826,
    651257337, 611799650, 574732583, 539911296, 507199724, 476470046, 447602185, 420483340,
};

void pnn_joint_state(const q16_t *s_all, int32_t agent, q16_t *joint)
{
    const int32_t self = agent < 0 ? 0 : (agent >= MIROSOT_N_AGENTS ? MIROSOT_N_AGENTS - 1 : agent);
    int32_t out = 0;
    for (int i = 0; i < MIROSOT_N_INPUTS; i++) {
        joint[out++] = s_all[self * MIROSOT_N_INPUTS + i];
    }
    for (int32_t p = 0; p < MIROSOT_N_AGENTS; p++) {
        if (p == self) {
            continue;
        }
        for (int i = 0; i < MIROSOT_N_INPUTS; i++) {
            joint[out++] = s_all[p * MIROSOT_N_INPUTS + i];
        }
    }
}

/* clamp to [0, Q16_ONE]; local (q16_clamp is in another unit: a call per component) */
static int64_t unit(q16_t v) { return v < 0 ? 0 : (v > Q16_ONE ? Q16_ONE : v); }

int64_t pnn_sq_distance(const q16_t *s, const q16_t *w, int32_t dim)
{
    const int32_t n = dim < 0 ? 0 : (dim > MIROSOT_PNN_DIM ? MIROSOT_PNN_DIM : dim);
    int64_t d2 = 0; /* Q32, < 24 * 2^32 */
    for (int32_t i = 0; i < n; i++) {
        const int64_t d = unit(s[i]) - unit(w[i]);
        d2 += d * d;
    }
    return d2;
}

/* pnn_sq_distance over all MIROSOT_PNN_DIM components, s already clamped (hot loop) */
static int64_t sq_distance_row(const q16_t *s, const q16_t *w)
{
    int64_t d2 = 0;
    for (int i = 0; i < MIROSOT_PNN_DIM; i++) {
        const int64_t d = s[i] - unit(w[i]);
        d2 += d * d;
    }
    return d2;
}

/* x * y / 2^30 for non-negative Q30 values, half up (unsigned: the same value, no
 * sign fix-ups in the hot loop) */
static uint64_t mul_q30(uint64_t x, uint64_t y) { return (x * y + (UINT64_C(1) << 29)) >> 30; }

/* pnn_exp_neg_q30 for 0 < x < EXP_ZERO_WHOLE * 2^24, where every term is non-negative:
 * unsigned divisions by the constants give the same quotients as signed ones */
static q30_t exp_neg_q30_positive(uint64_t x_q24)
{
    /* exp(-x) = exp(-whole) exp(-j/16) exp(-r), r < 1/16: the last by its Taylor
     * series to r^5 (truncation r^6/720 < 0.1 LSB), Horner in Q30, half up */
    const uint64_t whole = x_q24 >> 24;
    const uint64_t j = (x_q24 >> 20) & 15;
    const uint64_t r = (x_q24 & 0xFFFFF) << 6; /* Q24 -> Q30 */
    const uint64_t one = (uint64_t)Q30_ONE;
    uint64_t e = one - (r + 2) / 5;
    e = one - (mul_q30(r, e) + 2) / 4;
    e = one - (mul_q30(r, e) + 1) / 3;
    e = one - (mul_q30(r, e) + 1) / 2;
    e = one - mul_q30(r, e);
    return (q30_t)mul_q30((uint64_t)EXP_INT_Q30[whole], mul_q30((uint64_t)EXP_SIXTEENTH_Q30[j], e));
}

q30_t pnn_exp_neg_q30(int64_t x_q24)
{
    if (x_q24 <= 0) {
        return Q30_ONE;
    }
    if ((x_q24 >> 24) >= EXP_ZERO_WHOLE) {
        return 0;
    }
    return exp_neg_q30_positive((uint64_t)x_q24);
}

/* 2 sigma^2 in Q32 from the table's sigma, clamped to [1, SIGMA_CAP] */
static int64_t two_sigma_sq(q16_t sigma)
{
    const int64_t sig = sigma < 1 ? 1 : (sigma > SIGMA_CAP ? SIGMA_CAP : sigma);
    return 2 * sig * sig;
}

/* Eq 4 relative to the nearest sample for den = two_sigma_sq: once per call, not per sample */
static q30_t pattern_den(int64_t d2, int64_t d2_min, int64_t den)
{
    const int64_t rel = d2 - d2_min; /* Q32; the factor exp(-d2_min/2 sigma^2) cancels in Eq 8 */
    if (rel <= 0) {
        return Q30_ONE;
    }
    if (rel >= EXP_ZERO_WHOLE * den) {
        return 0; /* x >= 22 (Q24 rounding only adds): the result is 0, skip the division */
    }
    const uint64_t capped = (uint64_t)(rel > (INT64_C(1) << 37) ? (INT64_C(1) << 37) : rel); /* * 2^24 < 2^62 */
    const uint64_t x = (capped << 24) + (uint64_t)den / 2;
    const uint64_t q = x / (uint64_t)den; /* Eq 4, x in Q24 half up; < 22 * 2^24 + 1 */
    return q >> 24 >= EXP_ZERO_WHOLE ? 0 : exp_neg_q30_positive(q);
}

q30_t pnn_pattern(int64_t d2, int64_t d2_min, q16_t sigma)
{
    return pattern_den(d2, d2_min, two_sigma_sq(sigma));
}

/* v_K l_K (Eq 9 numerator times Eq 10 loss): < 2^24 * 2^26 = 2^50 */
static int64_t prior_loss(const mirosot_tables_t *t, int k)
{
    const q16_t l = t->pnn_loss[k];
    return (int64_t)t->pnn_class_count[k] * (l < 0 ? 0 : (l > MIROSOT_PNN_LOSS_MAX ? MIROSOT_PNN_LOSS_MAX : l));
}

/* Pass 2 of the pattern layer: Eq 4 relative to the nearest sample, Eq 5 sums, Eq 7 means.
 * d2[used * stride] are the squared distances of pass 1, in class and sample order. */
static void class_means(const mirosot_tables_t *t, const int64_t *d2, int32_t stride,
                        int64_t d2_min, int64_t den, q30_t *f)
{
    int32_t used = 0;
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        const int32_t n = (int32_t)t->pnn_n[k];
        f[k] = 0;
        if (n == 0 || prior_loss(t, k) == 0) {
            continue;
        }
        int64_t sum = 0; /* <= 64 * 2^30 */
        for (int32_t j = 0; j < n && used < MAX_SAMPLES; j++) {
            sum += pattern_den(d2[used++ * stride], d2_min, den); /* Eq 4, Eq 5 */
        }
        f[k] = (q30_t)((sum + n / 2) / n); /* Eq 7: the 1/n_K mean, half up */
    }
}

int32_t pnn_class_densities(const mirosot_tables_t *t, const q16_t *joint, q30_t *f)
{
    const int64_t den = two_sigma_sq(t->params[MIROSOT_PARAM_PNN_SIGMA]);
    q16_t w[MIROSOT_PNN_DIM], s[MIROSOT_PNN_DIM];
    int64_t d2[MAX_SAMPLES];
    int64_t d2_min = INT64_MAX;
    int32_t any = 0, used = 0;
    for (int i = 0; i < MIROSOT_PNN_DIM; i++) {
        s[i] = (q16_t)unit(joint[i]); /* once, not per sample */
    }
    /* pass 1: squared distances, each sample row read once; the smallest over the
     * samples of the contributing classes (h_K l_K > 0) */
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        const int32_t n = (int32_t)t->pnn_n[k];
        const int32_t contributes = n > 0 && prior_loss(t, k) > 0;
        for (int32_t j = 0; contributes && j < n && used < MAX_SAMPLES; j++) {
            mirosot_tables_sample_row(t, k, j, w);
            d2[used] = sq_distance_row(s, w);
            if (d2[used] < d2_min) {
                d2_min = d2[used];
            }
            used++;
        }
        any |= contributes;
    }
    class_means(t, d2, 1, d2_min, den, f); /* pass 2 */
    return any;
}

void pnn_priors(const mirosot_tables_t *t, q16_t *h)
{
    int64_t v = 0;
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        v += t->pnn_class_count[k];
    }
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        h[k] = v == 0 ? 0 : (q16_t)(((int64_t)t->pnn_class_count[k] * Q16_ONE + v / 2) / v); /* Eq 9 */
    }
}

/* Unsigned 128-bit value as two 64-bit words, for the exact Eq 8 products. */
typedef struct {
    uint64_t hi, lo;
} u128_t;

/* a * b for a < 2^63, b < 2^32: a = a1 2^32 + a0, both partial products < 2^63 */
static u128_t mul_u64_u32(uint64_t a, uint32_t b)
{
    const uint64_t p0 = (a & 0xFFFFFFFFu) * b;
    const uint64_t p1 = (a >> 32) * b;
    u128_t r;
    r.lo = p0 + (p1 << 32);
    r.hi = (p1 >> 32) + (r.lo < p0 ? 1u : 0u);
    return r;
}

static u128_t add_u128(u128_t a, u128_t b)
{
    u128_t r;
    r.lo = a.lo + b.lo;
    r.hi = a.hi + b.hi + (r.lo < a.lo ? 1u : 0u);
    return r;
}

static int bit_length_u128(u128_t a)
{
    int n = 0;
    uint64_t w = a.hi != 0 ? a.hi : a.lo;
    while (w != 0) {
        w >>= 1;
        n++;
    }
    return a.hi != 0 ? n + 64 : n;
}

/* floor(a / 2^s) for 0 <= s < 128, the result known to fit in 64 bits */
static uint64_t shr_u128(u128_t a, int s)
{
    if (s == 0) {
        return a.lo;
    }
    if (s >= 64) {
        return a.hi >> (s - 64);
    }
    return (a.lo >> s) | (a.hi << (64 - s));
}

/* Eq 8 from the class densities f (any: some class contributes) */
static void posteriors_from_densities(const mirosot_tables_t *t, int32_t any, const q30_t *f,
                                      q16_t *post)
{
    u128_t p[MIROSOT_N_ACTIONS];
    u128_t total = {0, 0};
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        /* Eq 8 numerator h_K l_K f_K with h_K = v_K / v: the common 1/v cancels, so
         * v_K l_K f_K (< 2^50 * 2^30) exactly, in 128 bits */
        p[k] = mul_u64_u32((uint64_t)prior_loss(t, k), (uint32_t)f[k]);
        total = add_u128(total, p[k]);
    }
    if (!any || (total.hi == 0 && total.lo == 0)) {
        /* No evidence: fall back to the priors, or uniform without counts. */
        q16_t h[MIROSOT_N_ACTIONS];
        int64_t h_total = 0;
        pnn_priors(t, h);
        for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
            h_total += h[k];
        }
        for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
            post[k] = h_total == 0 ? (Q16_ONE + 3) / 6 : h[k];
        }
        return;
    }
    const int bits = bit_length_u128(total);
    const int shift = bits > NORM_BITS ? bits - NORM_BITS : 0;
    int64_t scaled[MIROSOT_N_ACTIONS];
    int64_t scaled_total = 0;
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        scaled[k] = (int64_t)shr_u128(p[k], shift); /* a floor, < 2^46 */
        scaled_total += scaled[k];
    }
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        post[k] = (q16_t)((scaled[k] * Q16_ONE + scaled_total / 2) / scaled_total); /* Eq 8 normalised */
    }
}

void pnn_posteriors(const mirosot_tables_t *t, const q16_t *joint, q16_t *post)
{
    q30_t f[MIROSOT_N_ACTIONS];
    const int32_t any = pnn_class_densities(t, joint, f);
    posteriors_from_densities(t, any, f, post);
}

/* compile-time check: the joint state is 4 blocks of 6 (pnn_joint_state's layout), and
 * team_row_distances below spells out the four players' sums */
typedef char pnn_dim_is_four_agents_by_inputs[MIROSOT_PNN_DIM == MIROSOT_N_AGENTS * MIROSOT_N_INPUTS &&
                                              MIROSOT_N_AGENTS == 4 ? 1 : -1];

/* The four players against one block of a row: acc[p] += |s_p,i - w_i|^2 over the six
 * components, st holding the clamped states transposed (st[i * 4 + p] = s_p,i). Both sides
 * are in [0, Q16_ONE], so |d| <= 2^16 and each square is exact in uint64 (|d| as uint32
 * times itself); in this shape (constant counts) gcc -O2 vectorises the four players
 * (SSE2 pmuludq) on x86 and keeps scalar code on a Cortex-M or under -mgeneral-regs-only. */
static void block_distances(const int32_t *st, const int32_t *w, uint64_t *acc)
{
    size_t i, p; /* size_t: linear addresses under -fwrapv too */
    for (p = 0; p < (size_t)MIROSOT_N_AGENTS; p++) acc[p] = 0;
    for (i = 0; i < (size_t)MIROSOT_N_INPUTS; i++) {
        for (p = 0; p < (size_t)MIROSOT_N_AGENTS; p++) {
            const int32_t d = st[i * (size_t)MIROSOT_N_AGENTS + p] - w[i];
            const uint32_t ad = (uint32_t)(d < 0 ? -d : d);
            acc[p] += (uint64_t)ad * ad;
        }
    }
}

/* One stored row against the four agents' joint states. With D[p][b] = ||s_p - w_b||^2
 * (player p's clamped state against the row's block b), agent a's joint state puts s_a
 * in block 0 and each other player p in block p + 1 (p < a) or p (p > a), so its d2 is
 * D[a][0] + sum_{p != a} D[p][slot]: the same 24 exact squares as sq_distance_row,
 * summed in another order (exact integers, so the same integer). st: the four players'
 * clamped states transposed (block_distances). */
static void team_row_distances(const int32_t *st, const q16_t *row, int64_t *d2)
{
    int64_t dist[MIROSOT_N_AGENTS][MIROSOT_N_AGENTS];
    int32_t w[MIROSOT_PNN_DIM];
    for (int i = 0; i < MIROSOT_PNN_DIM; i++) {
        w[i] = (int32_t)unit(row[i]); /* once per row, not once per agent */
    }
    for (int b = 0; b < MIROSOT_N_AGENTS; b++) {
        uint64_t acc[MIROSOT_N_AGENTS];
        block_distances(st, &w[b * MIROSOT_N_INPUTS], acc);
        for (int p = 0; p < MIROSOT_N_AGENTS; p++) {
            dist[p][b] = (int64_t)acc[p]; /* <= 6 * 2^32 */
        }
    }
    for (int a = 0; a < MIROSOT_N_AGENTS; a++) {
        int64_t acc = dist[a][0];
        for (int p = 0; p < MIROSOT_N_AGENTS; p++) {
            if (p != a) {
                acc += dist[p][p < a ? p + 1 : p];
            }
        }
        d2[a] = acc;
    }
}

void pnn_posteriors_team(const mirosot_tables_t *t, const q16_t *s_all, q16_t *post)
{
    const int64_t den = two_sigma_sq(t->params[MIROSOT_PARAM_PNN_SIGMA]);
    q16_t w[MIROSOT_PNN_DIM];
    int32_t st[MIROSOT_PNN_DIM]; /* st[i * 4 + p] = player p's clamped s_i */
    int64_t d2[MAX_SAMPLES][MIROSOT_N_AGENTS];
    int64_t d2_min[MIROSOT_N_AGENTS];
    int32_t any = 0, used = 0;
    for (int p = 0; p < MIROSOT_N_AGENTS; p++) {
        for (int i = 0; i < MIROSOT_N_INPUTS; i++) {
            /* the joint states are permutations of s_all */
            st[i * MIROSOT_N_AGENTS + p] = (int32_t)unit(s_all[p * MIROSOT_N_INPUTS + i]);
        }
    }
    for (int a = 0; a < MIROSOT_N_AGENTS; a++) {
        d2_min[a] = INT64_MAX;
    }
    /* pass 1, as pnn_class_densities: every sample row of the contributing classes
     * read once for all four agents */
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        const int32_t n = (int32_t)t->pnn_n[k];
        const int32_t contributes = n > 0 && prior_loss(t, k) > 0;
        for (int32_t j = 0; contributes && j < n && used < MAX_SAMPLES; j++) {
            mirosot_tables_sample_row(t, k, j, w);
            team_row_distances(st, w, d2[used]);
            for (int a = 0; a < MIROSOT_N_AGENTS; a++) {
                if (d2[used][a] < d2_min[a]) {
                    d2_min[a] = d2[used][a];
                }
            }
            used++;
        }
        any |= contributes;
    }
    /* pass 2, per agent: Eq 4 relative to its nearest sample, Eq 5, Eq 7, then Eq 8 */
    for (int a = 0; a < MIROSOT_N_AGENTS; a++) {
        q30_t f[MIROSOT_N_ACTIONS];
        class_means(t, &d2[0][a], MIROSOT_N_AGENTS, d2_min[a], den, f);
        posteriors_from_densities(t, any, f, &post[a * MIROSOT_N_ACTIONS]);
    }
}

int32_t pnn_predict(const q16_t *post)
{
    int32_t best = 0;
    for (int k = 1; k < MIROSOT_N_ACTIONS; k++) {
        if (post[k] > post[best]) {
            best = k;
        }
    }
    return best + 1;
}

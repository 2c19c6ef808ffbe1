/* Table loader and accessors (tables.h; format in docs/tables.md).
 * Golden model: engine_c/golden/tables.py. */
#include "tables.h"

#include "crc32.h"

#include <string.h>

#define OFF_MF 32u
#define MF_RECORD 12u /* a, b, c: three int32 */
#define OFF_PARAMS (OFF_MF + 18u * MF_RECORD)
#define OFF_CONSEQUENTS (OFF_PARAMS + 4u * (uint32_t)MIROSOT_PARAM_COUNT)
#define OFF_Q (OFF_CONSEQUENTS + (uint32_t)MIROSOT_N_RULES)
#define PNN_CLASS_HEADER 12u /* v_K, l_K, n_K */
#define MAX_TOTAL_LENGTH 8388608u /* 8 MiB: the largest table (3 teammates, full PNN) is ~4 MiB */
#define N_RANGED_PARAMS 29 /* parameters before the skill slots, range-checked here */

/* Allowed range [lo, hi] of each non-skill parameter (raw Q16), and whether
 * it must be an integer (a multiple of Q16_ONE). Same numbers in golden/tables.py. */
static const int32_t PARAM_LO[N_RANGED_PARAMS] = {
    1, 1, 1, 1, 1, 1,                                /* lengths > 0 */
    1, 1, 1, 1, 1, 1, 1, 1,                          /* tau > 0 */
    1, 1, 1,                                         /* OFI kappa, mindis, maxdenominator */
    1, 0,                                            /* filter gain, rest speed */
    65536, 0, 0, 0,                                  /* K, hysteresis, prune, selection */
    1, 1, 1,                                         /* wheel speed, accel, frame period */
    1024, 0, 0,                                      /* sigma >= 1/64, lambda1, lambda2 */
};
static const int32_t PARAM_HI[N_RANGED_PARAMS] = {
    1073741824, 1073741824, 1073741824, 1073741824, 1073741824, 1073741824, /* 16384 mm */
    67108864, 67108864, 67108864, 67108864, 67108864, 67108864, 67108864, 67108864, /* 1024 */
    67108864, 1073741824, 1073741824,
    65536, 1073741824,
    65536000, 1073741824, 65535, 65536, /* K <= 1000, prune < 1, selection 0 or 1 */
    655360000, 655360000, 65536,        /* 10000 mm/s, 10000 mm/s per frame, 1 s */
    67108864, 67108864, 67108864,
};
static const uint8_t PARAM_INTEGER[N_RANGED_PARAMS] = {
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    1, 0, 0, 1, 0, 0, 0, 0, 0, 0,
};

/* Range [lo, hi] (raw Q16) of each skill slot (skills.h names them); 0 is
 * always accepted (the skill's default). Chosen so that the engine's
 * arithmetic on any accepted value stays inside int32 (docs/tables.md "Skill
 * slots"). A reserved slot has lo > hi: only 0. Same numbers in golden/tables.py. */
#define SK_MM(x) ((int32_t)(x) * 65536)
#define SK_SPEED SK_MM(10000) /* mm/s: the wheel speed limit's own maximum */
static const int32_t SKILL_LO[MIROSOT_N_SKILL_PARAMS] = {
    1, 1, 1, 1, 1, 1, 1, 1, 1, 1,                          /* 0-9 */
    1, 1, 1, 1, 1, 1, 1, 1, 1, 1,                          /* 10-19 */
    1, 1, 1, 1, 1, 1, 1, 1, 1, 1,                          /* 20-29 */
    1, 1, SK_MM(1), 1, SK_MM(1), 1, 1, SK_MM(1), 1, 1,     /* 30-39: frame counts >= 1 */
    1, 1, 1, 1, 1, 1, 1, 1,                                /* 40, reserved 41-47 */
};
static const int32_t SKILL_HI[MIROSOT_N_SKILL_PARAMS] = {
    SK_MM(1000), SK_MM(100), SK_MM(100), SK_MM(100), SK_MM(500),       /* posture_w .. arrive */
    SK_MM(100), SK_MM(1000), SK_MM(500), SK_SPEED, SK_SPEED,           /* k_heading .. shoot_speed */
    SK_MM(200), SK_SPEED, SK_MM(2000), SK_MM(2000), SK_MM(1000),       /* post_margin .. pass_lead */
    SK_SPEED, SK_SPEED, SK_MM(10), SK_SPEED, SK_MM(2000),              /* pass_speed .. clear_reach */
    Q16_ONE, SK_SPEED, SK_MM(1000), SK_MM(1000), SK_MM(1000),          /* mark_fraction .. arc_radius */
    SK_SPEED, SK_MM(900), SK_SPEED, SK_SPEED, SK_MM(1000),             /* keeper_speed .. kick_gap */
    SK_MM(2000), SK_SPEED, SK_MM(10000), SK_MM(1000), SK_MM(10000),    /* kick_through .. recover_frames */
    SK_SPEED, SK_MM(1000), SK_MM(30000), Q16_HALF_PI, SK_MM(100),      /* recover_speed .. keeper_k_rho */
    SK_MM(1000), 0, 0, 0, 0, 0, 0, 0,                                  /* clear_margin, reserved */
};

int32_t mirosot_tables_check_skills(const q16_t slots[48])
{
    for (int32_t i = 0; i < MIROSOT_N_SKILL_PARAMS; i++) {
        const int32_t v = slots[i];
        if (v != 0 && (v < SKILL_LO[i] || v > SKILL_HI[i])) {
            return i;
        }
    }
    return -1;
}

uint16_t mirosot_rd_u16le(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

uint32_t mirosot_rd_u32le(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

int32_t mirosot_rd_i32le(const uint8_t *p)
{
    const uint32_t u = mirosot_rd_u32le(p);
    /* two's complement without an implementation-defined narrowing */
    return u <= (uint32_t)INT32_MAX ? (int32_t)u : (int32_t)(u - 2147483648u) - INT32_MAX - 1;
}

static void zero_view(mirosot_tables_t *t)
{
    const mirosot_tables_t empty = {0};
    *t = empty;
}

static int fail(mirosot_tables_t *t, int code)
{
    zero_view(t);
    return code;
}

static int32_t pow6(int32_t e)
{
    int32_t r = 1;
    for (int32_t i = 0; i < e; i++) {
        r *= 6;
    }
    return r;
}

/* Header fields: sizes, Q formats and flags; 0 or an error code. */
static int check_header(const uint8_t *b)
{
    if (mirosot_rd_u32le(b) != (uint32_t)MIROSOT_TABLES_MAGIC) {
        return MIROSOT_TABLES_ERR_MAGIC;
    }
    if (mirosot_rd_u16le(b + 4) != MIROSOT_TABLES_VERSION) {
        return MIROSOT_TABLES_ERR_VERSION;
    }
    if (mirosot_rd_u16le(b + 6) != MIROSOT_TABLES_HEADER_SIZE || b[8] != MIROSOT_N_INPUTS ||
        b[9] != MIROSOT_N_TERMS || mirosot_rd_u16le(b + 10) != MIROSOT_N_RULES ||
        b[12] != MIROSOT_N_ACTIONS || b[13] != MIROSOT_N_AGENTS ||
        b[14] > MIROSOT_MAX_JOINT_TEAMMATES || b[15] != MIROSOT_PNN_DIM ||
        mirosot_rd_u16le(b + 16) > MIROSOT_PNN_MAX_PER_CLASS ||
        mirosot_rd_u16le(b + 18) != MIROSOT_PARAM_COUNT) {
        return MIROSOT_TABLES_ERR_SIZES;
    }
    if (b[20] != 16 || b[21] != 30) {
        return MIROSOT_TABLES_ERR_QFORMAT;
    }
    if (mirosot_rd_u16le(b + 22) != 0 || (mirosot_rd_u32le(b + 24) & ~(uint32_t)MIROSOT_TABLES_FLAG_Q) != 0) {
        return MIROSOT_TABLES_ERR_FLAGS;
    }
    return 0;
}

static int check_params(const mirosot_tables_t *t)
{
    for (int i = 0; i < N_RANGED_PARAMS; i++) {
        const int32_t v = t->params[i];
        if (v < PARAM_LO[i] || v > PARAM_HI[i] || (PARAM_INTEGER[i] && (v & 0xFFFF) != 0)) {
            return MIROSOT_TABLES_ERR_PARAM;
        }
    }
    return 0;
}

int mirosot_tables_load(mirosot_tables_t *t, const uint8_t *bytes, size_t len)
{
    if (t == NULL) {
        return MIROSOT_TABLES_ERR_NULL;
    }
    zero_view(t);
    if (bytes == NULL) {
        return MIROSOT_TABLES_ERR_NULL;
    }
    if (len < MIROSOT_TABLES_HEADER_SIZE) {
        return MIROSOT_TABLES_ERR_TRUNCATED;
    }
    const int header = check_header(bytes);
    if (header != 0) {
        return fail(t, header);
    }
    const uint32_t total = mirosot_rd_u32le(bytes + 28);
    if (total > MAX_TOTAL_LENGTH) {
        return fail(t, MIROSOT_TABLES_ERR_TOO_LARGE);
    }
    if (len < total) {
        return fail(t, MIROSOT_TABLES_ERR_TRUNCATED);
    }
    if (len > total) {
        return fail(t, MIROSOT_TABLES_ERR_TRAILING);
    }
    if (total < OFF_Q + 6u * PNN_CLASS_HEADER + 4u) {
        return fail(t, MIROSOT_TABLES_ERR_SIZES);
    }
    const uint32_t body = total - 4u;
    if (mirosot_crc32(bytes, body) != mirosot_rd_u32le(bytes + body)) {
        return fail(t, MIROSOT_TABLES_ERR_CRC);
    }

    t->bytes = bytes;
    t->length = total;
    t->crc = mirosot_rd_u32le(bytes + body);
    t->flags = mirosot_rd_u32le(bytes + 24);
    t->n_joint_teammates = bytes[14];
    t->n_joint = pow6(1 + t->n_joint_teammates);
    t->pnn_max_per_class = mirosot_rd_u16le(bytes + 16);

    /* Walk the variable part: the q block, then the six PNN classes. */
    uint32_t off = OFF_Q;
    if (t->flags & MIROSOT_TABLES_FLAG_Q) {
        t->q_offset = off;
        off += (uint32_t)MIROSOT_N_RULES * (uint32_t)t->n_joint * 4u; /* <= 3.8 MB: no wrap */
    }
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        if (off + PNN_CLASS_HEADER > body) {
            return fail(t, MIROSOT_TABLES_ERR_SIZES);
        }
        const uint32_t n_k = mirosot_rd_u32le(bytes + off + 8u);
        if (n_k > (uint32_t)t->pnn_max_per_class) {
            return fail(t, MIROSOT_TABLES_ERR_PNN);
        }
        t->pnn_class_count[k] = mirosot_rd_u32le(bytes + off);
        t->pnn_loss[k] = mirosot_rd_i32le(bytes + off + 4u);
        t->pnn_n[k] = n_k;
        t->pnn_offset[k] = off + PNN_CLASS_HEADER;
        off += PNN_CLASS_HEADER + n_k * (uint32_t)MIROSOT_PNN_DIM * 4u;
    }
    if (off != body) {
        return fail(t, MIROSOT_TABLES_ERR_SIZES);
    }

    /* Value ranges. */
    for (int i = 0; i < MIROSOT_N_MF; i++) {
        const uint8_t *p = bytes + OFF_MF + (uint32_t)i * MF_RECORD;
        t->mf_a[i] = mirosot_rd_i32le(p);
        t->mf_b[i] = mirosot_rd_i32le(p + 4);
        t->mf_c[i] = mirosot_rd_i32le(p + 8);
        if (t->mf_a[i] <= 0 || t->mf_b[i] < 1 || t->mf_b[i] > MIROSOT_MF_B_MAX) {
            return fail(t, MIROSOT_TABLES_ERR_MEMBERSHIP);
        }
    }
    for (int i = 0; i < MIROSOT_PARAM_COUNT; i++) {
        t->params[i] = mirosot_rd_i32le(bytes + OFF_PARAMS + 4u * (uint32_t)i);
    }
    if (check_params(t) != 0) {
        return fail(t, MIROSOT_TABLES_ERR_PARAM);
    }
    if (mirosot_tables_check_skills(&t->params[MIROSOT_PARAM_SKILL0]) >= 0) {
        return fail(t, MIROSOT_TABLES_ERR_SKILL);
    }
    t->consequents = bytes + OFF_CONSEQUENTS;
    for (int j = 0; j < MIROSOT_N_RULES; j++) {
        if (t->consequents[j] < 1 || t->consequents[j] > MIROSOT_N_ACTIONS) {
            return fail(t, MIROSOT_TABLES_ERR_CONSEQUENT);
        }
    }
    for (int k = 0; k < MIROSOT_N_ACTIONS; k++) {
        if (t->pnn_class_count[k] > MIROSOT_PNN_CLASS_COUNT_MAX || t->pnn_loss[k] < 0 ||
            t->pnn_loss[k] > MIROSOT_PNN_LOSS_MAX) {
            return fail(t, MIROSOT_TABLES_ERR_PNN);
        }
    }
    return MIROSOT_TABLES_OK;
}

q16_t mirosot_tables_param(const mirosot_tables_t *t, int32_t index)
{
    if (index < 0 || index >= MIROSOT_PARAM_COUNT) {
        return 0;
    }
    return t->params[index];
}

int32_t mirosot_tables_consequent(const mirosot_tables_t *t, int32_t rule)
{
    if (t->consequents == NULL || rule < 0 || rule >= MIROSOT_N_RULES) {
        return 0;
    }
    return t->consequents[rule];
}

int32_t mirosot_tables_has_q(const mirosot_tables_t *t) { return t->q_offset != 0; }

q16_t mirosot_tables_q(const mirosot_tables_t *t, int32_t rule, int32_t joint)
{
    if (t->q_offset == 0 || rule < 0 || rule >= MIROSOT_N_RULES || joint < 0 || joint >= t->n_joint) {
        return 0;
    }
    const uint32_t index = (uint32_t)rule * (uint32_t)t->n_joint + (uint32_t)joint;
    return mirosot_rd_i32le(t->bytes + t->q_offset + 4u * index);
}

q16_t mirosot_tables_sample(const mirosot_tables_t *t, int32_t cls, int32_t idx, int32_t comp)
{
    if (t->bytes == NULL || cls < 0 || cls >= MIROSOT_N_ACTIONS || idx < 0 ||
        (uint32_t)idx >= t->pnn_n[cls] || comp < 0 || comp >= MIROSOT_PNN_DIM) {
        return 0;
    }
    const uint32_t index = (uint32_t)idx * (uint32_t)MIROSOT_PNN_DIM + (uint32_t)comp;
    return mirosot_rd_i32le(t->bytes + t->pnn_offset[cls] + 4u * index);
}

void mirosot_tables_sample_row(const mirosot_tables_t *t, int32_t cls, int32_t idx, q16_t *row)
{
    if (t->bytes == NULL || cls < 0 || cls >= MIROSOT_N_ACTIONS || idx < 0 ||
        (uint32_t)idx >= t->pnn_n[cls]) {
        for (int i = 0; i < MIROSOT_PNN_DIM; i++) {
            row[i] = 0;
        }
        return;
    }
    const uint8_t *p = t->bytes + t->pnn_offset[cls] + 4u * (uint32_t)idx * (uint32_t)MIROSOT_PNN_DIM;
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
    memcpy(row, p, 4u * (size_t)MIROSOT_PNN_DIM); /* the stored bytes are the values: no cast */
#else
    for (int i = 0; i < MIROSOT_PNN_DIM; i++, p += 4) {
        /* little-endian assembly on the contiguous row; the sign as mirosot_rd_i32le */
        const uint32_t u = (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
                           ((uint32_t)p[3] << 24);
        row[i] = u <= (uint32_t)INT32_MAX ? (int32_t)u : (int32_t)(u - 2147483648u) - INT32_MAX - 1;
    }
#endif
}

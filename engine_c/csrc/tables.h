/* The versioned binary table format (docs/tables.md byte by byte) and its
 * validating loader. The loader fills a view: small fixed parts are decoded
 * into the struct, bulk parts (q values, PNN samples) stay in the caller's
 * bytes, read by the little-endian accessors below. The caller keeps the
 * bytes alive as long as the view is used. */
#ifndef MIROSOT_TABLES_H
#define MIROSOT_TABLES_H

#include <stddef.h>
#include <stdint.h>

#include "fixed.h"

/* cdef-begin */
#define MIROSOT_TABLES_MAGIC 1414484813 /* bytes "MSOT" read as a little-endian u32 */
#define MIROSOT_TABLES_VERSION 1
#define MIROSOT_TABLES_HEADER_SIZE 32
#define MIROSOT_N_INPUTS 6
#define MIROSOT_N_TERMS 3
#define MIROSOT_N_MF 18 /* inputs x terms */
#define MIROSOT_N_RULES 729
#define MIROSOT_N_ACTIONS 6
#define MIROSOT_N_AGENTS 4 /* learning field players, robots 1..4 */
#define MIROSOT_MAX_JOINT_TEAMMATES 3
#define MIROSOT_MAX_JOINT 1296 /* 6^(1 + 3) */
#define MIROSOT_PNN_DIM 24 /* joint state: 4 players x 6 state variables */
#define MIROSOT_PNN_MAX_PER_CLASS 64
#define MIROSOT_MF_B_MAX 4 /* bell exponent b in 1..4, so the power 2b is an integer */
#define MIROSOT_PNN_LOSS_MAX 67108864 /* l_K <= 1024.0 (Q16), keeps h*l*f in int64 */
#define MIROSOT_PNN_CLASS_COUNT_MAX 16777216 /* v_K <= 2^24 */
#define MIROSOT_TABLES_FLAG_Q 1 /* the joint-action q values are present */

/* Error codes of mirosot_tables_load (engine_c/tables.py maps them to messages). */
#define MIROSOT_TABLES_OK 0
#define MIROSOT_TABLES_ERR_NULL -1
#define MIROSOT_TABLES_ERR_TRUNCATED -2
#define MIROSOT_TABLES_ERR_MAGIC -3
#define MIROSOT_TABLES_ERR_VERSION -4
#define MIROSOT_TABLES_ERR_SIZES -5
#define MIROSOT_TABLES_ERR_QFORMAT -6
#define MIROSOT_TABLES_ERR_FLAGS -7
#define MIROSOT_TABLES_ERR_TRAILING -8
#define MIROSOT_TABLES_ERR_CRC -9
#define MIROSOT_TABLES_ERR_MEMBERSHIP -10
#define MIROSOT_TABLES_ERR_PARAM -11
#define MIROSOT_TABLES_ERR_CONSEQUENT -12
#define MIROSOT_TABLES_ERR_PNN -13
#define MIROSOT_TABLES_ERR_TOO_LARGE -14
#define MIROSOT_TABLES_ERR_SKILL -15 /* a skill slot outside its range (docs/tables.md) */

/* Indices into the parameter block (every value Q16; integer-valued ones
 * are stored as n * 65536). Ranges checked by the loader: docs/tables.md. */
enum {
    MIROSOT_PARAM_FIELD_LENGTH = 0,  /* mm */
    MIROSOT_PARAM_FIELD_WIDTH = 1,   /* mm */
    MIROSOT_PARAM_GOAL_WIDTH = 2,    /* mm */
    MIROSOT_PARAM_GOAL_DEPTH = 3,    /* mm */
    MIROSOT_PARAM_ROBOT_SIZE = 4,    /* mm */
    MIROSOT_PARAM_BALL_RADIUS = 5,   /* mm */
    MIROSOT_PARAM_TAU1 = 6,          /* Eq 20 */
    MIROSOT_PARAM_TAU2 = 7,          /* Eq 21 */
    MIROSOT_PARAM_TAU31 = 8,         /* Eq 22 */
    MIROSOT_PARAM_TAU32 = 9,         /* Eq 22 */
    MIROSOT_PARAM_TAU41 = 10,        /* Eq 23 */
    MIROSOT_PARAM_TAU42 = 11,        /* Eq 23 */
    MIROSOT_PARAM_TAU5 = 12,         /* Eq 24 */
    MIROSOT_PARAM_TAU6 = 13,         /* Eq 25 */
    MIROSOT_PARAM_OFI_KAPPA = 14,    /* OFI step 1 */
    MIROSOT_PARAM_OFI_MINDIS = 15,   /* mm */
    MIROSOT_PARAM_OFI_MAXDEN = 16,   /* mm, maxdenominator */
    MIROSOT_PARAM_BALL_FILTER_GAIN = 17, /* in (0, 1] */
    MIROSOT_PARAM_BALL_REST_SPEED = 18,  /* mm/s */
    MIROSOT_PARAM_DECISION_PERIOD = 19,  /* K, frames, integer >= 1 */
    MIROSOT_PARAM_ROLE_HYSTERESIS = 20,  /* posture units, >= 0 */
    MIROSOT_PARAM_RULE_PRUNE = 21,       /* rule strength threshold in [0, 1) */
    MIROSOT_PARAM_SELECTION_MODE = 22,   /* 0 = Eq 26 nearest action, 1 = q-max */
    MIROSOT_PARAM_WHEEL_SPEED_LIMIT = 23, /* mm/s */
    MIROSOT_PARAM_WHEEL_ACCEL_LIMIT = 24, /* mm/s per frame */
    MIROSOT_PARAM_FRAME_PERIOD = 25,      /* s */
    MIROSOT_PARAM_PNN_SIGMA = 26,         /* Eq 4 */
    MIROSOT_PARAM_PNN_LAMBDA1 = 27,       /* Eq 10 */
    MIROSOT_PARAM_PNN_LAMBDA2 = 28,       /* Eq 10 */
    MIROSOT_PARAM_SKILL0 = 29,            /* 48 slots named by the skills header */
    MIROSOT_PARAM_COUNT = 77
};
#define MIROSOT_N_SKILL_PARAMS 48

typedef struct {
    const uint8_t *bytes; /* the caller's table bytes */
    uint32_t length;      /* total length, CRC included */
    int32_t n_joint_teammates; /* 0..3 */
    int32_t n_joint;           /* 6^(1 + n_joint_teammates) */
    int32_t pnn_max_per_class; /* 0..MIROSOT_PNN_MAX_PER_CLASS */
    uint32_t flags;
    q16_t mf_a[18]; /* bell width a > 0, index input * 3 + term */
    int32_t mf_b[18]; /* bell exponent b in 1..4 (an integer, not Q16) */
    q16_t mf_c[18]; /* bell centre c */
    q16_t params[77]; /* MIROSOT_PARAM_* */
    const uint8_t *consequents; /* 729 bytes, action 1..6 per rule */
    uint32_t q_offset; /* byte offset of the q values; 0 when absent */
    uint32_t pnn_class_count[6]; /* v_K of Eq 9 */
    q16_t pnn_loss[6];           /* l_K of Eq 10 */
    uint32_t pnn_n[6];           /* stored samples per class, n_K */
    uint32_t pnn_offset[6];      /* byte offset of class K's first sample */
    uint32_t crc;
} mirosot_tables_t;

/* Validate bytes[0..len) and fill *t. Returns MIROSOT_TABLES_OK or one
 * MIROSOT_TABLES_ERR_* code; on error *t is zeroed. */
int mirosot_tables_load(mirosot_tables_t *t, const uint8_t *bytes, size_t len);

/* The first of the 48 skill slots (MIROSOT_PARAM_SKILL0 + index) outside its
 * range (0 = the skill's default, else within the slot's [lo, hi] of
 * docs/tables.md; the reserved slots 41..47 must be 0), or -1 when all are in
 * range. The loader refuses such a table with MIROSOT_TABLES_ERR_SKILL; this
 * names the slot. */
int32_t mirosot_tables_check_skills(const q16_t slots[48]);

/* Little-endian reads (byte assembly, no unaligned casts). */
uint16_t mirosot_rd_u16le(const uint8_t *p);
uint32_t mirosot_rd_u32le(const uint8_t *p);
int32_t mirosot_rd_i32le(const uint8_t *p);

/* Accessors; an index out of range reads 0. */
q16_t mirosot_tables_param(const mirosot_tables_t *t, int32_t index);
int32_t mirosot_tables_consequent(const mirosot_tables_t *t, int32_t rule);
int32_t mirosot_tables_has_q(const mirosot_tables_t *t);
/* q value of (rule, joint action index) in Q16; joint = (a_self - 1) * 6^m
 * + sum_i (a_teammate_i - 1) * 6^(m - i), i = 1..m (docs/tables.md). */
q16_t mirosot_tables_q(const mirosot_tables_t *t, int32_t rule, int32_t joint);
/* Component comp of stored sample idx of class cls (0-based: action cls + 1). */
q16_t mirosot_tables_sample(const mirosot_tables_t *t, int32_t cls, int32_t idx, int32_t comp);
/* All MIROSOT_PNN_DIM components of one stored sample into row[24], checked once
 * (the PNN's hot loop); an out-of-range sample reads as zeros. */
void mirosot_tables_sample_row(const mirosot_tables_t *t, int32_t cls, int32_t idx, q16_t *row);
/* cdef-end */

#endif

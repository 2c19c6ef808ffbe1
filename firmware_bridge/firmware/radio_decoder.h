/* Robot-side decoder of the MiroSot team radio packet (see docs/radio.md).
 *
 * C99, no malloc, no globals, no I/O: every byte of state lives in a struct
 * the caller owns. Feed it one received byte at a time (from a UART interrupt
 * or a ring buffer), and call radio_robot_tick() from a timer so the
 * watchdog can stop the motors when packets stop arriving.
 *
 * Only the region between cdef-begin and cdef-end is read by cffi, so it
 * holds nothing cffi's parser cannot take (no includes, no expressions).
 */
#ifndef RADIO_DECODER_H
#define RADIO_DECODER_H

#include <stddef.h>
#include <stdint.h>

/* cdef-begin */
#define RADIO_VERSION 1        /* first byte of every raw packet */
#define RADIO_ROBOTS 5         /* robots per team, ids 0..4 */
#define RADIO_WHEELS 10        /* left, right per robot */
#define RADIO_RAW_LEN 26       /* version, seq(2), flags, 10 x int16, crc(2) */
#define RADIO_COBS_LEN 27      /* RADIO_RAW_LEN + 1 COBS overhead byte */
#define RADIO_FLAG_STOP_ALL 1  /* every robot stops, whatever the wheel fields say */

enum radio_result {
    RADIO_NONE = 0,            /* byte taken, no frame ended */
    RADIO_PACKET = 1,          /* a valid packet ended; see decoder.last */
    RADIO_ERR_TOO_LONG = -1,   /* frame longer than RADIO_COBS_LEN */
    RADIO_ERR_COBS = -2,       /* not a valid COBS block */
    RADIO_ERR_LENGTH = -3,     /* decoded length is not RADIO_RAW_LEN */
    RADIO_ERR_VERSION = -4,    /* unknown protocol version */
    RADIO_ERR_CRC = -5,        /* CRC-16/CCITT-FALSE mismatch */
    RADIO_ERR_ARG = -6         /* bad argument (NULL, robot id, timeout, capacity) */
};

typedef struct {
    uint16_t seq;
    uint8_t flags;
    int16_t wheels[10];        /* robot i: left wheels[2i], right wheels[2i+1], mm/s */
} radio_packet_t;

typedef struct {
    uint8_t buf[27];           /* COBS bytes of the frame in progress */
    uint8_t len;               /* bytes held in buf */
    uint8_t overflow;          /* frame grew past buf: discard it at its delimiter */
    radio_packet_t last;       /* the last valid packet */
    uint32_t packets_ok;       /* valid packets decoded */
    uint32_t frames_bad;       /* non-empty frames rejected */
} radio_decoder_t;

typedef struct {
    radio_decoder_t dec;
    uint32_t timeout_ms;       /* watchdog: no valid packet for this long -> motors zero */
    uint32_t ms_since_valid;   /* saturates, never wraps */
    int16_t left;              /* motor set-points to apply, mm/s */
    int16_t right;
    uint8_t robot_id;
    uint8_t timed_out;         /* 1 until the first packet and after every timeout */
} radio_robot_t;

uint16_t radio_crc16_ccitt_false(const uint8_t *data, size_t len);
int radio_cobs_decode(const uint8_t *in, size_t in_len, uint8_t *out, size_t out_cap,
                      size_t *out_len);
int radio_parse_raw(const uint8_t *raw, size_t len, radio_packet_t *out);
void radio_decoder_init(radio_decoder_t *d);
int radio_decoder_push(radio_decoder_t *d, uint8_t byte);
int radio_packet_robot(const radio_packet_t *p, uint8_t robot_id, int16_t *left,
                       int16_t *right);
int radio_robot_init(radio_robot_t *r, uint8_t robot_id, uint32_t timeout_ms);
int radio_robot_rx_byte(radio_robot_t *r, uint8_t byte);
void radio_robot_tick(radio_robot_t *r, uint32_t elapsed_ms);
/* cdef-end */

#endif /* RADIO_DECODER_H */

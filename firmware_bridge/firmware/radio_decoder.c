/* Robot-side radio decoder; the protocol is described in docs/radio.md and
 * mirrored in Python by firmware_bridge/radio.py (same test vectors). */
#include "radio_decoder.h"

/* CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, xorout 0.
 * Bitwise rather than a 512-byte table: RAM and flash are scarce on a robot. */
uint16_t radio_crc16_ccitt_false(const uint8_t *data, size_t len)
{
    uint16_t crc = 0xFFFFu;
    if (data == NULL) {
        return crc;
    }
    for (size_t i = 0; i < len; i++) {
        crc = (uint16_t)(crc ^ (uint16_t)((uint16_t)data[i] << 8));
        for (int bit = 0; bit < 8; bit++) {
            if (crc & 0x8000u) {
                crc = (uint16_t)((uint16_t)(crc << 1) ^ 0x1021u);
            } else {
                crc = (uint16_t)(crc << 1);
            }
        }
    }
    return crc;
}

/* Decode one COBS block (no delimiter). Never writes at or past out[out_cap]. */
int radio_cobs_decode(const uint8_t *in, size_t in_len, uint8_t *out, size_t out_cap,
                      size_t *out_len)
{
    size_t i = 0;
    size_t n = 0;
    if (in == NULL || out_len == NULL || (out == NULL && out_cap > 0)) {
        return RADIO_ERR_ARG;
    }
    *out_len = 0;
    if (in_len == 0) {
        return RADIO_ERR_COBS;
    }
    while (i < in_len) {
        uint8_t code = in[i];
        size_t end = i + (size_t)code;
        if (code == 0 || end > in_len) {
            return RADIO_ERR_COBS;
        }
        for (size_t k = i + 1; k < end; k++) {
            if (in[k] == 0) {
                return RADIO_ERR_COBS;
            }
            if (n >= out_cap) {
                return RADIO_ERR_LENGTH;
            }
            out[n++] = in[k];
        }
        i = end;
        /* A code below 255 stands for a zero after its run, except at the end. */
        if (code < 255u && i < in_len) {
            if (n >= out_cap) {
                return RADIO_ERR_LENGTH;
            }
            out[n++] = 0;
        }
    }
    *out_len = n;
    return 0;
}

static uint16_t get_u16le(const uint8_t *p)
{
    return (uint16_t)((uint16_t)p[0] | (uint16_t)((uint16_t)p[1] << 8));
}

/* Two's complement from the wire without relying on implementation-defined
 * unsigned-to-signed conversion. */
static int16_t get_i16le(const uint8_t *p)
{
    uint16_t u = get_u16le(p);
    if (u < 0x8000u) {
        return (int16_t)u;
    }
    return (int16_t)(-(int16_t)(0xFFFFu - u) - 1);
}

int radio_parse_raw(const uint8_t *raw, size_t len, radio_packet_t *out)
{
    if (raw == NULL || out == NULL) {
        return RADIO_ERR_ARG;
    }
    if (len != RADIO_RAW_LEN) {
        return RADIO_ERR_LENGTH;
    }
    if (raw[0] != RADIO_VERSION) {
        return RADIO_ERR_VERSION;
    }
    if (radio_crc16_ccitt_false(raw, RADIO_RAW_LEN - 2) != get_u16le(raw + RADIO_RAW_LEN - 2)) {
        return RADIO_ERR_CRC;
    }
    out->seq = get_u16le(raw + 1);
    out->flags = raw[3];
    for (int w = 0; w < RADIO_WHEELS; w++) {
        out->wheels[w] = get_i16le(raw + 4 + 2 * w);
    }
    return 0;
}

void radio_decoder_init(radio_decoder_t *d)
{
    if (d == NULL) {
        return;
    }
    for (size_t i = 0; i < sizeof d->buf; i++) {
        d->buf[i] = 0;
    }
    d->len = 0;
    d->overflow = 0;
    d->last.seq = 0;
    d->last.flags = 0;
    for (int w = 0; w < RADIO_WHEELS; w++) {
        d->last.wheels[w] = 0;
    }
    d->packets_ok = 0;
    d->frames_bad = 0;
}

static int end_frame(radio_decoder_t *d)
{
    uint8_t raw[RADIO_RAW_LEN];
    size_t raw_len = 0;
    radio_packet_t pkt;
    int rc;
    if (d->overflow) {
        rc = RADIO_ERR_TOO_LONG;
    } else {
        rc = radio_cobs_decode(d->buf, d->len, raw, sizeof raw, &raw_len);
        if (rc == 0) {
            rc = radio_parse_raw(raw, raw_len, &pkt);
        }
    }
    d->len = 0;
    d->overflow = 0;
    if (rc != 0) {
        if (d->frames_bad < UINT32_MAX) {
            d->frames_bad++;
        }
        return rc;
    }
    d->last = pkt;
    if (d->packets_ok < UINT32_MAX) {
        d->packets_ok++;
    }
    return RADIO_PACKET;
}

/* One received byte. A zero ends a frame; empty frames (two zeros in a row,
 * as between back-to-back packets) are not errors. */
int radio_decoder_push(radio_decoder_t *d, uint8_t byte)
{
    if (d == NULL) {
        return RADIO_ERR_ARG;
    }
    if (byte == 0) {
        if (d->len == 0 && !d->overflow) {
            return RADIO_NONE;
        }
        return end_frame(d);
    }
    if (d->len < sizeof d->buf) {
        d->buf[d->len] = byte;
        d->len++;
    } else {
        d->overflow = 1;
    }
    return RADIO_NONE;
}

int radio_packet_robot(const radio_packet_t *p, uint8_t robot_id, int16_t *left,
                       int16_t *right)
{
    if (p == NULL || left == NULL || right == NULL || robot_id >= RADIO_ROBOTS) {
        return RADIO_ERR_ARG;
    }
    if (p->flags & RADIO_FLAG_STOP_ALL) {
        *left = 0;
        *right = 0;
    } else {
        *left = p->wheels[2 * robot_id];
        *right = p->wheels[2 * robot_id + 1];
    }
    return 0;
}

int radio_robot_init(radio_robot_t *r, uint8_t robot_id, uint32_t timeout_ms)
{
    if (r == NULL || robot_id >= RADIO_ROBOTS || timeout_ms == 0) {
        return RADIO_ERR_ARG;
    }
    radio_decoder_init(&r->dec);
    r->timeout_ms = timeout_ms;
    r->ms_since_valid = timeout_ms;
    r->left = 0;
    r->right = 0;
    r->robot_id = robot_id;
    r->timed_out = 1; /* motors stay still until the first valid packet */
    return 0;
}

int radio_robot_rx_byte(radio_robot_t *r, uint8_t byte)
{
    int rc;
    if (r == NULL) {
        return RADIO_ERR_ARG;
    }
    rc = radio_decoder_push(&r->dec, byte);
    if (rc == RADIO_PACKET) {
        int16_t left = 0;
        int16_t right = 0;
        (void)radio_packet_robot(&r->dec.last, r->robot_id, &left, &right);
        r->left = left;
        r->right = right;
        r->ms_since_valid = 0;
        r->timed_out = 0;
    }
    return rc;
}

void radio_robot_tick(radio_robot_t *r, uint32_t elapsed_ms)
{
    if (r == NULL) {
        return;
    }
    if (elapsed_ms > UINT32_MAX - r->ms_since_valid) {
        r->ms_since_valid = UINT32_MAX;
    } else {
        r->ms_since_valid += elapsed_ms;
    }
    if (r->ms_since_valid >= r->timeout_ms) {
        r->left = 0;
        r->right = 0;
        r->timed_out = 1;
    }
}

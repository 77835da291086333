/* SPDX-License-Identifier: MIT */
/* flexarm/protocol.h - the rig wire protocol: framing, messages, incremental decoder.
 *
 * Shared by the host (serial rig session) and the rig firmware; no heap, no stdio.
 * Full description with a byte-level example: docs/protocol.md.
 *
 * A frame on the wire:
 *
 *     COBS(payload)  t0 t1 t2  0x00
 *
 *   payload  = version u8 | type u8 | seq u16 | body   (all fields little-endian)
 *   COBS     = consistent-overhead byte stuffing: no 0x00 inside the frame, so 0x00
 *              is the delimiter and a receiver resynchronises at the next 0x00.
 *   t0 t1 t2 = CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, no final
 *              xor; check("123456789") = 0x29B1) of the COBS bytes, 7 bits per byte
 *              with bit 7 set: t0 = 0x80|crc[6:0], t1 = 0x80|crc[13:7], t2 = 0x80|crc[15:14].
 *
 * Why the CRC covers the stuffed bytes rather than the payload: a corrupted COBS
 * code byte moves zeros around the decoded payload, which can be a multi-byte error
 * the CRC might miss.  Over the stuffed bytes every single-byte substitution (other
 * than to 0x00) is a single-byte error, which CRC-16 always detects; a substitution
 * by 0x00 cuts the frame, and the head is rejected by the exact per-type length.
 * The trailer never contains 0x00 and is decoded strictly (one wire form per CRC).
 *
 * Floats travel as IEEE-754 binary32 bit patterns; the message structs hold them as
 * float so that what a struct says is exactly what the wire carries.
 */
#ifndef FLEXARM_PROTOCOL_H
#define FLEXARM_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#define FA_PROTO_VERSION 2   /* 2: HELLO carries the design identity, START the design it expects */

/* On a little-endian machine a field's bytes are its object representation: one
 * (unaligned) load or store (fields, and four bytes at a time in the CRC and COBS loops), which compilers emit for a 4-byte memcpy.  Elsewhere the
 * explicit shifts.  The bytes on the wire are the same either way. */
#if defined(__BYTE_ORDER__) && defined(__ORDER_LITTLE_ENDIAN__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
#define FA__PROTO_LE 1
#else
#define FA__PROTO_LE 0
#endif


#define FA_PROTO_NAME_LEN 16          /* rig name field, NUL-padded, at most 15 characters */
#define FA_PROTO_DESIGN_NAME_LEN 24   /* HELLO design name field, NUL-padded, at most 23 characters */
#define FA_PROTO_MAX_INTER 6          /* intermediate sensors per SAMPLE */
#define FA_PROTO_HEADER_LEN 4         /* version, type, seq */
#define FA_PROTO_TRAILER_LEN 3        /* CRC-16 in three 7-bit groups */

/* body lengths of the messages (SAMPLE: plus 4 bytes per intermediate sensor) */
#define FA_PROTO_HELLO_LEN 101
#define FA_PROTO_START_LEN 13
#define FA_PROTO_COMMAND_LEN 5
#define FA_PROTO_SAMPLE_LEN 29
#define FA_PROTO_FAULT_LEN 6
#define FA_PROTO_ACK_LEN 4
#define FA_PROTO_STATUS_LEN 15

/* Longest payload (a HELLO), and longest frame on the
 * wire including the delimiter.  Payloads stay below 254 bytes, so COBS adds one byte. */
#define FA_PROTO_MAX_PAYLOAD (FA_PROTO_HEADER_LEN + FA_PROTO_HELLO_LEN)
typedef char fa__proto_hello_is_longest[FA_PROTO_HELLO_LEN >= FA_PROTO_SAMPLE_LEN + 4 * FA_PROTO_MAX_INTER ? 1 : -1];
#define FA_PROTO_MAX_FRAME (FA_PROTO_MAX_PAYLOAD + 1 + FA_PROTO_TRAILER_LEN + 1)

typedef enum {
    FA_MSG_HELLO_REQ = 0x01,   /* host -> rig: send HELLO */
    FA_MSG_HELLO = 0x02,       /* rig -> host: identity, sensors, limits (on boot and on request) */
    FA_MSG_START = 0x03,       /* host -> rig: start sampling; answered by ACK */
    FA_MSG_COMMAND = 0x04,     /* host -> rig: current [A] or motor-angle reference [rad] */
    FA_MSG_SAMPLE = 0x05,      /* rig -> host: one sampling period's measurements */
    FA_MSG_STOP = 0x06,        /* host -> rig: stop, zero current, clear latched faults; ACK */
    FA_MSG_ESTOP = 0x07,       /* host -> rig: zero current now, latched until STOP */
    FA_MSG_FAULT = 0x08,       /* rig -> host: a fault was latched */
    FA_MSG_ACK = 0x09,         /* rig -> host: result of START / STOP */
    FA_MSG_STATUS_REQ = 0x0A,  /* host -> rig: send STATUS */
    FA_MSG_STATUS = 0x0B       /* rig -> host: state and counters */
} fa_msg_type;

/* START.mode and COMMAND.mode */
typedef enum {
    FA_MODE_CURRENT = 0,       /* host closes both loops; COMMAND carries the current [A] */
    FA_MODE_INNER = 1          /* rig closes the inner loop; COMMAND carries θmr [rad] */
} fa_rig_mode;

/* HELLO.sensors bits */
#define FA_SENSOR_ENCODER 0x01u
#define FA_SENSOR_TIP 0x02u
#define FA_SENSOR_INTERMEDIATE 0x04u
#define FA_SENSOR_CURRENT 0x08u

/* SAMPLE.status bits */
#define FA_STATUS_RUNNING 0x0001u      /* a session is active */
#define FA_STATUS_FAULT 0x0002u        /* a fault is latched: current is zero */
#define FA_STATUS_ESTOP 0x0004u        /* ESTOP is latched: current is zero */
#define FA_STATUS_CMD_STALE 0x0008u    /* no new COMMAND since the previous period */
#define FA_STATUS_SENSOR_BAD 0x0010u   /* a sensor read failed this period */
#define FA_STATUS_OVERRUN 0x0020u      /* the period started late (at least one period lost) */
#define FA_STATUS_CMD_GAP 0x0040u      /* COMMAND sequence numbers skipped since last period */

/* FAULT.code and ACK.result (0 = ok) */
typedef enum {
    FA_FAULT_NONE = 0,
    FA_FAULT_WATCHDOG = 1,        /* detail: µs since the last valid COMMAND */
    FA_FAULT_CURRENT_LIMIT = 2,   /* detail: the current that would have been applied [A] */
    FA_FAULT_ANGLE_LIMIT = 3,     /* detail: motor angle [rad] */
    FA_FAULT_ESTOP = 4,           /* detail: 0 */
    FA_FAULT_BAD_COMMAND = 5,     /* detail: the command value (wrong mode or not finite) */
    FA_FAULT_BAD_START = 6,       /* ACK only; detail n/a: period or mode not supported */
    FA_FAULT_LATCHED = 7,         /* ACK only: START refused while a fault/ESTOP is latched */
    FA_FAULT_SENSOR = 8,          /* detail: 0; a sensor read failed while running */
    FA_FAULT_CONFIG = 9,          /* detail: the masses the rig's inner loop is for; the firmware
                                     was built for another arm than its sensors measure (sent
                                     after HELLO and before the ACK refusing START) */
    FA_FAULT_DESIGN = 10          /* ACK only: START's design hash is not the rig's (HELLO) */
} fa_fault_code;

/* HELLO.clock: what paces the rig's clock */
typedef enum {
    FA_CLOCK_UNKNOWN = 0,
    FA_CLOCK_HOST = 1,            /* a virtual rig: the host's monotonic clock */
    FA_CLOCK_CRYSTAL = 2,         /* the board's crystal (HSE) through the PLL */
    FA_CLOCK_INTERNAL = 3         /* the internal RC oscillator (HSI): the crystal failed to start */
} fa_clock_source;

/* STATUS.state */
typedef enum { FA_RIG_IDLE = 0, FA_RIG_RUNNING = 1 } fa_rig_state;

typedef struct {
    char name[FA_PROTO_NAME_LEN];  /* NUL-terminated */
    uint8_t sensors;               /* FA_SENSOR_* bits */
    uint8_t n_intermediate;        /* intermediate sensors in each SAMPLE, <= FA_PROTO_MAX_INTER */
    uint8_t modes;                 /* bit (1 << fa_rig_mode) set when the mode is available */
    uint32_t counts_per_rev;       /* encoder counts per motor revolution */
    float current_limit;           /* |current| above this faults [A] */
    float angle_limit;             /* |θm| above this faults [rad] */
    uint32_t min_period_us, max_period_us;
    uint32_t watchdog_us;          /* default COMMAND watchdog */
    /* the design identity (protocol 2; flexarm/design_hash.h) */
    uint32_t design_hash;          /* over the six block hashes */
    uint32_t block_hash[6];        /* inner, coulomb, decoupling, clamp, rig, link */
    uint32_t baud;                 /* the board's line speed [bit/s] (0: not a UART) */
    uint8_t clock;                 /* fa_clock_source */
    uint8_t design_flags;          /* FA_DESIGN_* bits of the inner loop */
    char design_name[FA_PROTO_DESIGN_NAME_LEN]; /* the config the design came from, NUL-terminated ("" unknown) */
} fa_msg_hello;

typedef struct {
    uint32_t period_us;
    uint8_t mode;                  /* fa_rig_mode */
    uint32_t watchdog_us;          /* 0 = the rig's default */
    uint32_t design_hash;          /* the design the host expects (HELLO.design_hash); 0 = any */
} fa_msg_start;

typedef struct {
    uint8_t mode;                  /* must equal the session's mode */
    float value;                   /* current [A] or θmr [rad] */
} fa_msg_command;

typedef struct {
    uint32_t index;                /* period number since START, from 0 */
    uint32_t t_us;                 /* rig clock at the sampling instant (wraps after 71 min) */
    int32_t encoder;               /* motor encoder counts */
    float tip;                     /* tip sensor [rad] */
    float current;                 /* measured motor current [A] */
    float current_cmd;             /* current applied at this sampling instant [A] */
    uint16_t status;               /* FA_STATUS_* bits */
    uint16_t cmd_seq;              /* seq of the latest COMMAND accepted */
    uint8_t n_inter;               /* <= FA_PROTO_MAX_INTER */
    float inter[FA_PROTO_MAX_INTER]; /* intermediate sensors θ1..θ(n-1) [rad] */
} fa_msg_sample;

typedef struct {
    uint16_t code;                 /* fa_fault_code */
    float detail;
} fa_msg_fault;

typedef struct {
    uint8_t type;                  /* the acknowledged message type */
    uint8_t result;                /* fa_fault_code, 0 = accepted */
    uint16_t seq;                  /* its sequence number */
} fa_msg_ack;

typedef struct {
    uint8_t state;                 /* fa_rig_state */
    uint16_t fault;                /* latched fa_fault_code, 0 = none */
    uint32_t frames_ok;            /* frames the rig decoded */
    uint32_t frames_dropped;       /* frames the rig rejected, all reasons */
    uint32_t tx_dropped;           /* frames the rig could not queue for sending */
} fa_msg_status;

/* ---- rig-side stops and the clock: unsolicited rig -> host frames ------------------------
 * Types appended after the first eleven (0x0C..0x0F are left free); the version stays 1:
 * a host that predates them counts them as frames of an unknown type and carries on. */
#define FA_MSG_RIG_STOP 0x10       /* rig -> host: the rig cut the drive on its own, and why */
#define FA_MSG_CLOCK 0x11          /* rig -> host: the MCU runs on its fallback clock */
#define FA_PROTO_RIG_STOP_LEN 11
#define FA_PROTO_CLOCK_LEN 6

/* RIG_STOP.reason */
#define FA_STOP_LOCAL_ESTOP 1      /* the rig's e-stop input; code FA_FAULT_ESTOP; sent before that FAULT */
#define FA_STOP_FAULT 2            /* a fault latched while running; code and detail as its FAULT, sent after it */
#define FA_STOP_CLOCK 3            /* the crystal failed while running; code FA_FAULT_CLOCK, detail the new
                                      core clock [Hz] */
#define FA_STOP_CPU_FAULT 4        /* after a reset that a CPU fault caused (sent after HELLO at boot):
                                      code the exception number (2 NMI, 3 HardFault, 4 MemManage, 5 BusFault,
                                      6 UsageFault, others: an unexpected interrupt), where the stacked PC */

/* FAULT.code of a crystal failure while running (CLOCK and RIG_STOP follow the FAULT) */
#define FA_FAULT_CLOCK 16

/* CLOCK.source, CLOCK.event */
#define FA_CLOCK_HSE 0             /* the crystal (through the PLL) */
#define FA_CLOCK_HSI 1             /* the internal RC oscillator: about 1 % accurate */
#define FA_CLOCK_AT_BOOT 0         /* the crystal did not start; sent after every HELLO */
#define FA_CLOCK_AT_RUNTIME 1      /* the clock security system saw the crystal stop */

typedef struct {
    uint8_t reason;                /* FA_STOP_* */
    uint16_t code;                 /* fa_fault_code (FA_STOP_CPU_FAULT: the exception number) */
    float detail;                  /* as the FAULT's */
    uint32_t where;                /* the period index it happened at (FA_STOP_CPU_FAULT: the PC) */
} fa_msg_rig_stop;

typedef struct {
    uint8_t source;                /* FA_CLOCK_HSE / FA_CLOCK_HSI */
    uint8_t event;                 /* FA_CLOCK_AT_BOOT / FA_CLOCK_AT_RUNTIME */
    uint32_t sysclk_hz;            /* the core clock now */
} fa_msg_clock;

typedef struct {
    uint8_t type;                  /* fa_msg_type */
    uint16_t seq;                  /* sender's frame counter */
    union {
        fa_msg_hello hello;
        fa_msg_start start;
        fa_msg_command command;
        fa_msg_sample sample;
        fa_msg_fault fault;
        fa_msg_ack ack;
        fa_msg_status status;
        fa_msg_rig_stop rig_stop;
        fa_msg_clock clock;
    } u;
} fa_msg;

/* Result of decoding one frame; the decoder counts drops by these reasons. */
#define FA_PROTO_OK 0
#define FA_PROTO_ERUNT (-1)      /* shorter than the smallest frame */
#define FA_PROTO_ECRC (-2)       /* CRC mismatch or malformed CRC trailer */
#define FA_PROTO_ECOBS (-3)      /* byte stuffing inconsistent */
#define FA_PROTO_EVERSION (-4)   /* other protocol version */
#define FA_PROTO_ETYPE (-5)      /* unknown message type */
#define FA_PROTO_ELENGTH (-6)    /* body length does not match the type */
#define FA_PROTO_EOVERSIZE (-7)  /* longer than FA_PROTO_MAX_FRAME */

typedef struct {
    uint32_t frames_ok;
    uint32_t runt, bad_crc, bad_cobs, bad_version, bad_type, bad_length, oversize;
} fa_proto_stats;

typedef struct {
    uint8_t buf[FA_PROTO_MAX_FRAME];  /* stuffed bytes of the frame being received */
    size_t len;
    size_t frame_len;                 /* length of the last complete frame in buf (until the next byte) */
    int overflow;                     /* the frame in progress is too long: skip to the delimiter */
    uint8_t last_bad_version;         /* version byte of the last frame dropped for its version */
    fa_proto_stats stats;
} fa_proto_decoder;

/* ---- CRC-16/CCITT-FALSE ------------------------------------------------------------- */

/* Table-driven, one byte per step: fa_crc16_table[b] is the CRC register after shifting
 * b (as the top byte) through the polynomial eight times.  The same CRC as the bit-by-bit
 * definition (tests/test_protocol.c checks both); 512 bytes of constant data. */
static const uint16_t fa_crc16_table[256] = {
    0x0000u, 0x1021u, 0x2042u, 0x3063u, 0x4084u, 0x50A5u, 0x60C6u, 0x70E7u,
    0x8108u, 0x9129u, 0xA14Au, 0xB16Bu, 0xC18Cu, 0xD1ADu, 0xE1CEu, 0xF1EFu,
    0x1231u, 0x0210u, 0x3273u, 0x2252u, 0x52B5u, 0x4294u, 0x72F7u, 0x62D6u,
    0x9339u, 0x8318u, 0xB37Bu, 0xA35Au, 0xD3BDu, 0xC39Cu, 0xF3FFu, 0xE3DEu,
    0x2462u, 0x3443u, 0x0420u, 0x1401u, 0x64E6u, 0x74C7u, 0x44A4u, 0x5485u,
    0xA56Au, 0xB54Bu, 0x8528u, 0x9509u, 0xE5EEu, 0xF5CFu, 0xC5ACu, 0xD58Du,
    0x3653u, 0x2672u, 0x1611u, 0x0630u, 0x76D7u, 0x66F6u, 0x5695u, 0x46B4u,
    0xB75Bu, 0xA77Au, 0x9719u, 0x8738u, 0xF7DFu, 0xE7FEu, 0xD79Du, 0xC7BCu,
    0x48C4u, 0x58E5u, 0x6886u, 0x78A7u, 0x0840u, 0x1861u, 0x2802u, 0x3823u,
    0xC9CCu, 0xD9EDu, 0xE98Eu, 0xF9AFu, 0x8948u, 0x9969u, 0xA90Au, 0xB92Bu,
    0x5AF5u, 0x4AD4u, 0x7AB7u, 0x6A96u, 0x1A71u, 0x0A50u, 0x3A33u, 0x2A12u,
    0xDBFDu, 0xCBDCu, 0xFBBFu, 0xEB9Eu, 0x9B79u, 0x8B58u, 0xBB3Bu, 0xAB1Au,
    0x6CA6u, 0x7C87u, 0x4CE4u, 0x5CC5u, 0x2C22u, 0x3C03u, 0x0C60u, 0x1C41u,
    0xEDAEu, 0xFD8Fu, 0xCDECu, 0xDDCDu, 0xAD2Au, 0xBD0Bu, 0x8D68u, 0x9D49u,
    0x7E97u, 0x6EB6u, 0x5ED5u, 0x4EF4u, 0x3E13u, 0x2E32u, 0x1E51u, 0x0E70u,
    0xFF9Fu, 0xEFBEu, 0xDFDDu, 0xCFFCu, 0xBF1Bu, 0xAF3Au, 0x9F59u, 0x8F78u,
    0x9188u, 0x81A9u, 0xB1CAu, 0xA1EBu, 0xD10Cu, 0xC12Du, 0xF14Eu, 0xE16Fu,
    0x1080u, 0x00A1u, 0x30C2u, 0x20E3u, 0x5004u, 0x4025u, 0x7046u, 0x6067u,
    0x83B9u, 0x9398u, 0xA3FBu, 0xB3DAu, 0xC33Du, 0xD31Cu, 0xE37Fu, 0xF35Eu,
    0x02B1u, 0x1290u, 0x22F3u, 0x32D2u, 0x4235u, 0x5214u, 0x6277u, 0x7256u,
    0xB5EAu, 0xA5CBu, 0x95A8u, 0x8589u, 0xF56Eu, 0xE54Fu, 0xD52Cu, 0xC50Du,
    0x34E2u, 0x24C3u, 0x14A0u, 0x0481u, 0x7466u, 0x6447u, 0x5424u, 0x4405u,
    0xA7DBu, 0xB7FAu, 0x8799u, 0x97B8u, 0xE75Fu, 0xF77Eu, 0xC71Du, 0xD73Cu,
    0x26D3u, 0x36F2u, 0x0691u, 0x16B0u, 0x6657u, 0x7676u, 0x4615u, 0x5634u,
    0xD94Cu, 0xC96Du, 0xF90Eu, 0xE92Fu, 0x99C8u, 0x89E9u, 0xB98Au, 0xA9ABu,
    0x5844u, 0x4865u, 0x7806u, 0x6827u, 0x18C0u, 0x08E1u, 0x3882u, 0x28A3u,
    0xCB7Du, 0xDB5Cu, 0xEB3Fu, 0xFB1Eu, 0x8BF9u, 0x9BD8u, 0xABBBu, 0xBB9Au,
    0x4A75u, 0x5A54u, 0x6A37u, 0x7A16u, 0x0AF1u, 0x1AD0u, 0x2AB3u, 0x3A92u,
    0xFD2Eu, 0xED0Fu, 0xDD6Cu, 0xCD4Du, 0xBDAAu, 0xAD8Bu, 0x9DE8u, 0x8DC9u,
    0x7C26u, 0x6C07u, 0x5C64u, 0x4C45u, 0x3CA2u, 0x2C83u, 0x1CE0u, 0x0CC1u,
    0xEF1Fu, 0xFF3Eu, 0xCF5Du, 0xDF7Cu, 0xAF9Bu, 0xBFBAu, 0x8FD9u, 0x9FF8u,
    0x6E17u, 0x7E36u, 0x4E55u, 0x5E74u, 0x2E93u, 0x3EB2u, 0x0ED1u, 0x1EF0u,
};

/* The register is kept in the top half of 32 bits: the table index is then the top byte
 * XOR the data byte with no masking, and the shift drops the byte that left by itself.
 * Four bytes are loaded at a time where the byte order allows. */
#define FA__CRC_STEP(c, b) ((c) << 8 ^ (uint32_t)fa_crc16_table[((c) >> 24) ^ (b)] << 16)
static inline uint16_t fa_crc16_update(uint16_t crc, const uint8_t *p, size_t n)
{
    uint32_t c = (uint32_t)crc << 16;
#if FA__PROTO_LE
    for (; n >= 4; n -= 4, p += 4) {
        uint32_t w;
        memcpy(&w, p, 4);
        c = FA__CRC_STEP(c, w & 0xFFu);
        c = FA__CRC_STEP(c, (w >> 8) & 0xFFu);
        c = FA__CRC_STEP(c, (w >> 16) & 0xFFu);
        c = FA__CRC_STEP(c, w >> 24);
    }
#endif
    for (; n > 0; n--) c = FA__CRC_STEP(c, *p++);
    return (uint16_t)(c >> 16);
}

static inline uint16_t fa_crc16(const uint8_t *p, size_t n) { return fa_crc16_update(0xFFFFu, p, n); }

/* ---- COBS ---------------------------------------------------------------------------- */

/* Stuff n bytes into out (room for n + n/254 + 1 bytes); returns the stuffed length. */
static inline size_t fa_cobs_encode(const uint8_t *in, size_t n, uint8_t *out)
{
    size_t i, code_pos = 0, o = 1;
    uint8_t code = 1;
    for (i = 0; i < n; i++) {
        if (in[i] == 0) {
            out[code_pos] = code;
            code_pos = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            /* a full block; the canonical form opens no empty block after the last byte */
            if (++code == 0xFF && i + 1 < n) {
                out[code_pos] = code;
                code_pos = o++;
                code = 1;
            }
        }
    }
    out[code_pos] = code;
    return o;
}

/* Unstuff n bytes (no delimiter) into out (room for cap bytes).  Strict: a zero byte,
 * a block running past the end, or output beyond cap is an error.  Returns the
 * unstuffed length, or -1. */
static inline long fa_cobs_decode(const uint8_t *in, size_t n, uint8_t *out, size_t cap)
{
    const uint8_t *p = in, *end = in + n, *block_end;
    uint8_t *o = out, *o_end = out + cap;
    while (p < end) {
        size_t len = (size_t)*p++ - 1u;   /* data bytes in this block; a code of 0 wraps to huge */
        if (len > (size_t)(end - p) || len > (size_t)(o_end - o)) return -1;
        block_end = p + len;
#if FA__PROTO_LE
        for (; block_end - p >= 4; p += 4, o += 4) {   /* four bytes at a time, none of them zero */
            uint32_t w;
            memcpy(&w, p, 4);
            if (~(((w & 0x7F7F7F7Fu) + 0x7F7F7F7Fu) | w | 0x7F7F7F7Fu)) return -1;
            memcpy(o, &w, 4);
        }
#endif
        for (; p < block_end; p++) {
            if (*p == 0) return -1;
            *o++ = *p;
        }
        if (len != 0xFEu && p < end) {
            if (o == o_end) return -1;
            *o++ = 0;
        }
    }
    return (long)(o - out);
}

/* ---- little-endian fields ------------------------------------------------------------ */

static inline uint8_t *fa__put_u8(uint8_t *p, uint8_t v) { p[0] = v; return p + 1; }
static inline uint8_t *fa__put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)(v >> 8);
    return p + 2;
}
static inline uint8_t *fa__put_u32(uint8_t *p, uint32_t v)
{
#if FA__PROTO_LE
    memcpy(p, &v, 4);
#else
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
    p[2] = (uint8_t)((v >> 16) & 0xFFu);
    p[3] = (uint8_t)(v >> 24);
#endif
    return p + 4;
}
static inline uint8_t *fa__put_i32(uint8_t *p, int32_t v) { return fa__put_u32(p, (uint32_t)v); }
static inline uint8_t *fa__put_f32(uint8_t *p, float v)
{
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    return fa__put_u32(p, u);
}

static inline uint16_t fa__get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (uint16_t)(p[1] << 8)); }
static inline uint32_t fa__get_u32(const uint8_t *p)
{
#if FA__PROTO_LE
    uint32_t u;
    memcpy(&u, p, 4);
    return u;
#else
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
#endif
}
static inline int32_t fa__get_i32(const uint8_t *p)
{
    uint32_t u = fa__get_u32(p);
    /* two's complement without relying on implementation-defined conversion */
    return (u & 0x80000000u) ? (int32_t)(-(int32_t)((~u) & 0x7FFFFFFFu) - 1) : (int32_t)u;
}
static inline float fa__get_f32(const uint8_t *p)
{
    uint32_t u = fa__get_u32(p);
    float f;
    memcpy(&f, &u, sizeof f);
    return f;
}

/* float binary32 is assumed (memcpy of 4 bytes); fail the build where it is not */
typedef char fa__proto_float_is_32_bits[(sizeof(float) == 4 && sizeof(uint32_t) == 4) ? 1 : -1];

/* ---- messages ------------------------------------------------------------------------ */

/* The RIG_STOP and CLOCK bodies (kept apart from the first eleven types' code). */
static inline int fa__proto_ext_body_len(int type)
{
    return type == FA_MSG_RIG_STOP ? FA_PROTO_RIG_STOP_LEN : type == FA_MSG_CLOCK ? FA_PROTO_CLOCK_LEN : -1;
}

static inline uint8_t *fa__proto_ext_put(const fa_msg *m, uint8_t *p)
{
    if (m->type == FA_MSG_RIG_STOP) {
        p = fa__put_u8(p, m->u.rig_stop.reason);
        p = fa__put_u16(p, m->u.rig_stop.code);
        p = fa__put_f32(p, m->u.rig_stop.detail);
        p = fa__put_u32(p, m->u.rig_stop.where);
    } else if (m->type == FA_MSG_CLOCK) {
        p = fa__put_u8(p, m->u.clock.source);
        p = fa__put_u8(p, m->u.clock.event);
        p = fa__put_u32(p, m->u.clock.sysclk_hz);
    }
    return p;
}

static inline void fa__proto_ext_get(fa_msg *m, const uint8_t *p)
{
    if (m->type == FA_MSG_RIG_STOP) {
        m->u.rig_stop.reason = p[0];
        m->u.rig_stop.code = fa__get_u16(p + 1);
        m->u.rig_stop.detail = fa__get_f32(p + 3);
        m->u.rig_stop.where = fa__get_u32(p + 7);
    } else if (m->type == FA_MSG_CLOCK) {
        m->u.clock.source = p[0];
        m->u.clock.event = p[1];
        m->u.clock.sysclk_hz = fa__get_u32(p + 2);
    }
}

/* Body length of a message of this type, or -1 for an unknown type (SAMPLE: with n_inter). */
static inline int fa_proto_body_len(int type, int n_inter)
{
    switch (type) {
    case FA_MSG_HELLO_REQ: case FA_MSG_STOP: case FA_MSG_ESTOP: case FA_MSG_STATUS_REQ: return 0;
    case FA_MSG_HELLO: return FA_PROTO_HELLO_LEN;
    case FA_MSG_START: return FA_PROTO_START_LEN;
    case FA_MSG_COMMAND: return FA_PROTO_COMMAND_LEN;
    case FA_MSG_SAMPLE: return FA_PROTO_SAMPLE_LEN + 4 * n_inter;
    case FA_MSG_FAULT: return FA_PROTO_FAULT_LEN;
    case FA_MSG_ACK: return FA_PROTO_ACK_LEN;
    case FA_MSG_STATUS: return FA_PROTO_STATUS_LEN;
    default: return fa__proto_ext_body_len(type);
    }
}

/* Serialise m into payload (room for FA_PROTO_MAX_PAYLOAD); returns its length or 0. */
static inline size_t fa_proto_serialise(const fa_msg *m, uint8_t *payload)
{
    uint8_t *p = payload;
    int k;
    if (m->type == FA_MSG_SAMPLE && m->u.sample.n_inter > FA_PROTO_MAX_INTER) return 0;
    if (fa_proto_body_len(m->type, 0) < 0) return 0;
    p = fa__put_u8(p, FA_PROTO_VERSION);
    p = fa__put_u8(p, m->type);
    p = fa__put_u16(p, m->seq);
    switch (m->type) {
    case FA_MSG_HELLO: {
        const fa_msg_hello *h = &m->u.hello;
        int ended = 0;
        for (k = 0; k < FA_PROTO_NAME_LEN; k++) {
            if (k == FA_PROTO_NAME_LEN - 1 || h->name[k] == '\0') ended = 1;
            p = fa__put_u8(p, ended ? 0 : (uint8_t)h->name[k]);
        }
        p = fa__put_u8(p, h->sensors);
        p = fa__put_u8(p, h->n_intermediate);
        p = fa__put_u8(p, h->modes);
        p = fa__put_u32(p, h->counts_per_rev);
        p = fa__put_f32(p, h->current_limit);
        p = fa__put_f32(p, h->angle_limit);
        p = fa__put_u32(p, h->min_period_us);
        p = fa__put_u32(p, h->max_period_us);
        p = fa__put_u32(p, h->watchdog_us);
        p = fa__put_u32(p, h->design_hash);
        for (k = 0; k < 6; k++) p = fa__put_u32(p, h->block_hash[k]);
        p = fa__put_u32(p, h->baud);
        p = fa__put_u8(p, h->clock);
        p = fa__put_u8(p, h->design_flags);
        ended = 0;
        for (k = 0; k < FA_PROTO_DESIGN_NAME_LEN; k++) {
            if (k == FA_PROTO_DESIGN_NAME_LEN - 1 || h->design_name[k] == '\0') ended = 1;
            p = fa__put_u8(p, ended ? 0 : (uint8_t)h->design_name[k]);
        }
        break;
    }
    case FA_MSG_START:
        p = fa__put_u32(p, m->u.start.period_us);
        p = fa__put_u8(p, m->u.start.mode);
        p = fa__put_u32(p, m->u.start.watchdog_us);
        p = fa__put_u32(p, m->u.start.design_hash);
        break;
    case FA_MSG_COMMAND:
        p = fa__put_u8(p, m->u.command.mode);
        p = fa__put_f32(p, m->u.command.value);
        break;
    case FA_MSG_SAMPLE: {
        const fa_msg_sample *s = &m->u.sample;
        p = fa__put_u32(p, s->index);
        p = fa__put_u32(p, s->t_us);
        p = fa__put_i32(p, s->encoder);
        p = fa__put_f32(p, s->tip);
        p = fa__put_f32(p, s->current);
        p = fa__put_f32(p, s->current_cmd);
        p = fa__put_u16(p, s->status);
        p = fa__put_u16(p, s->cmd_seq);
        p = fa__put_u8(p, s->n_inter);
        for (k = 0; k < s->n_inter; k++) p = fa__put_f32(p, s->inter[k]);
        break;
    }
    case FA_MSG_FAULT:
        p = fa__put_u16(p, m->u.fault.code);
        p = fa__put_f32(p, m->u.fault.detail);
        break;
    case FA_MSG_ACK:
        p = fa__put_u8(p, m->u.ack.type);
        p = fa__put_u8(p, m->u.ack.result);
        p = fa__put_u16(p, m->u.ack.seq);
        break;
    case FA_MSG_STATUS:
        p = fa__put_u8(p, m->u.status.state);
        p = fa__put_u16(p, m->u.status.fault);
        p = fa__put_u32(p, m->u.status.frames_ok);
        p = fa__put_u32(p, m->u.status.frames_dropped);
        p = fa__put_u32(p, m->u.status.tx_dropped);
        break;
    default: /* empty bodies, and RIG_STOP and CLOCK */
        p = fa__proto_ext_put(m, p);
        break;
    }
    return (size_t)(p - payload);
}

/* Parse a payload (unstuffed, CRC already checked) into *m.  Returns FA_PROTO_OK or a
 * FA_PROTO_E* code; *m is only meaningful on FA_PROTO_OK.  Sets type, seq and every
 * field of that type's member (a SAMPLE's unused inter[] to 0); the rest of the union
 * is left as it was. */
static inline int fa_proto_parse(const uint8_t *payload, size_t n, fa_msg *m)
{
    const uint8_t *p = payload + FA_PROTO_HEADER_LEN;
    int body, k, n_inter = 0;
    if (n < FA_PROTO_HEADER_LEN) return FA_PROTO_ELENGTH;
    if (payload[0] != FA_PROTO_VERSION) return FA_PROTO_EVERSION;
    if (payload[1] == FA_MSG_SAMPLE && n > FA_PROTO_HEADER_LEN + 28) n_inter = payload[FA_PROTO_HEADER_LEN + 28];
    if (n_inter > FA_PROTO_MAX_INTER) return FA_PROTO_ELENGTH;
    body = fa_proto_body_len(payload[1], n_inter);
    if (body < 0) return FA_PROTO_ETYPE;
    if (n != (size_t)(FA_PROTO_HEADER_LEN + body)) return FA_PROTO_ELENGTH;
    m->type = payload[1];
    m->seq = fa__get_u16(payload + 2);
    switch (m->type) {
    case FA_MSG_HELLO: {
        fa_msg_hello *h = &m->u.hello;
        for (k = 0; k < FA_PROTO_NAME_LEN; k++) h->name[k] = (char)p[k];
        h->name[FA_PROTO_NAME_LEN - 1] = '\0';
        p += FA_PROTO_NAME_LEN;
        h->sensors = p[0];
        h->n_intermediate = p[1];
        h->modes = p[2];
        h->counts_per_rev = fa__get_u32(p + 3);
        h->current_limit = fa__get_f32(p + 7);
        h->angle_limit = fa__get_f32(p + 11);
        h->min_period_us = fa__get_u32(p + 15);
        h->max_period_us = fa__get_u32(p + 19);
        h->watchdog_us = fa__get_u32(p + 23);
        h->design_hash = fa__get_u32(p + 27);
        for (k = 0; k < 6; k++) h->block_hash[k] = fa__get_u32(p + 31 + 4 * k);
        h->baud = fa__get_u32(p + 55);
        h->clock = p[59];
        h->design_flags = p[60];
        for (k = 0; k < FA_PROTO_DESIGN_NAME_LEN; k++) h->design_name[k] = (char)p[61 + k];
        h->design_name[FA_PROTO_DESIGN_NAME_LEN - 1] = '\0';
        break;
    }
    case FA_MSG_START:
        m->u.start.period_us = fa__get_u32(p);
        m->u.start.mode = p[4];
        m->u.start.watchdog_us = fa__get_u32(p + 5);
        m->u.start.design_hash = fa__get_u32(p + 9);
        break;
    case FA_MSG_COMMAND:
        m->u.command.mode = p[0];
        m->u.command.value = fa__get_f32(p + 1);
        break;
    case FA_MSG_SAMPLE: {
        fa_msg_sample *s = &m->u.sample;
        s->index = fa__get_u32(p);
        s->t_us = fa__get_u32(p + 4);
        s->encoder = fa__get_i32(p + 8);
        s->tip = fa__get_f32(p + 12);
        s->current = fa__get_f32(p + 16);
        s->current_cmd = fa__get_f32(p + 20);
        s->status = fa__get_u16(p + 24);
        s->cmd_seq = fa__get_u16(p + 26);
        s->n_inter = p[28];
        for (k = 0; k < s->n_inter; k++) s->inter[k] = fa__get_f32(p + 29 + 4 * k);
        for (; k < FA_PROTO_MAX_INTER; k++) s->inter[k] = 0.0f;
        break;
    }
    case FA_MSG_FAULT:
        m->u.fault.code = fa__get_u16(p);
        m->u.fault.detail = fa__get_f32(p + 2);
        break;
    case FA_MSG_ACK:
        m->u.ack.type = p[0];
        m->u.ack.result = p[1];
        m->u.ack.seq = fa__get_u16(p + 2);
        break;
    case FA_MSG_STATUS:
        m->u.status.state = p[0];
        m->u.status.fault = fa__get_u16(p + 1);
        m->u.status.frames_ok = fa__get_u32(p + 3);
        m->u.status.frames_dropped = fa__get_u32(p + 7);
        m->u.status.tx_dropped = fa__get_u32(p + 11);
        break;
    default:
        fa__proto_ext_get(m, p);
        break;
    }
    return FA_PROTO_OK;
}

/* Encode m as a complete frame (stuffed payload, CRC trailer, 0x00 delimiter) into out.
 * Returns the frame length including the delimiter, or 0 when m is invalid (unknown
 * type, too many intermediate sensors) or cap is too small.
 *
 * One buffer, no copies: the payload is serialised at out + 1 and stuffed in place.
 * Payloads are shorter than 254 bytes, so COBS keeps every byte where it is and only
 * rewrites each zero as the length of the block after it (the first block's length goes
 * to out[0]); the result is fa_cobs_encode's, byte for byte. */
typedef char fa__proto_payload_fits_one_cobs_block[FA_PROTO_MAX_PAYLOAD < 254 ? 1 : -1];
static inline size_t fa_proto_encode(const fa_msg *m, uint8_t *out, size_t cap)
{
    size_t n;
    uint8_t *p, *end, *code = out;
    uint16_t crc;
    int body = fa_proto_body_len(m->type, m->type == FA_MSG_SAMPLE ? m->u.sample.n_inter : 0);
    if (body < 0 || (m->type == FA_MSG_SAMPLE && m->u.sample.n_inter > FA_PROTO_MAX_INTER)) return 0;
    if (cap < (size_t)(FA_PROTO_HEADER_LEN + body) + 1 + FA_PROTO_TRAILER_LEN + 1) return 0;
    n = fa_proto_serialise(m, out + 1);
    p = out + 1;
    end = p + n;
#if FA__PROTO_LE && defined(__GNUC__)
    /* four bytes at a time: z has bit 7 set in exactly the zero bytes of w */
    for (; end - p >= 4; p += 4) {
        uint32_t w, z;
        memcpy(&w, p, 4);
        z = ~(((w & 0x7F7F7F7Fu) + 0x7F7F7F7Fu) | w | 0x7F7F7F7Fu);
        for (; z != 0; z &= z - 1u) {
            uint8_t *zero = p + (__builtin_ctz(z) >> 3);
            *code = (uint8_t)(zero - code);
            code = zero;
        }
    }
#endif
    for (; p < end; p++)
        if (*p == 0) {
            *code = (uint8_t)(p - code);
            code = p;
        }
    *code = (uint8_t)(p - code);
    crc = fa_crc16(out, n + 1);
    out[n + 1] = (uint8_t)(0x80u | (crc & 0x7Fu));
    out[n + 2] = (uint8_t)(0x80u | ((crc >> 7) & 0x7Fu));
    out[n + 3] = (uint8_t)(0x80u | (crc >> 14));
    out[n + 4] = 0x00;
    return n + 1 + FA_PROTO_TRAILER_LEN + 1;
}

/* Decode one complete frame (its bytes without the delimiter).  Returns FA_PROTO_OK or
 * the reason it was rejected. */
static inline int fa_proto_decode_frame(const uint8_t *frame, size_t n, fa_msg *m)
{
    uint8_t payload[FA_PROTO_MAX_PAYLOAD];
    size_t s;
    uint16_t crc;
    long len;
    if (n > FA_PROTO_MAX_FRAME - 1) return FA_PROTO_EOVERSIZE;
    if (n < 1 + FA_PROTO_HEADER_LEN + FA_PROTO_TRAILER_LEN) return FA_PROTO_ERUNT;
    s = n - FA_PROTO_TRAILER_LEN;
    if (!(frame[s] & 0x80u) || !(frame[s + 1] & 0x80u) || (frame[s + 2] & 0xFCu) != 0x80u)
        return FA_PROTO_ECRC;
    crc = (uint16_t)((frame[s] & 0x7Fu) | ((uint16_t)(frame[s + 1] & 0x7Fu) << 7) |
                     ((uint16_t)(frame[s + 2] & 0x03u) << 14));
    if (crc != fa_crc16(frame, s)) return FA_PROTO_ECRC;
    len = fa_cobs_decode(frame, s, payload, sizeof payload);
    if (len < 0) return FA_PROTO_ECOBS;
    return fa_proto_parse(payload, (size_t)len, m);
}

/* ---- incremental decoder ------------------------------------------------------------- */

static inline void fa_proto_decoder_init(fa_proto_decoder *d)
{
    memset(d, 0, sizeof *d);
}

/* Frames dropped, all reasons. */
static inline uint32_t fa_proto_dropped(const fa_proto_stats *st)
{
    return st->runt + st->bad_crc + st->bad_cobs + st->bad_version + st->bad_type + st->bad_length +
           st->oversize;
}

/* Take one received byte.  Returns 1 when it completed a valid frame (then *out holds
 * the message and d->buf[0..frame_len) the frame), 0 otherwise.  Empty frames (0x00
 * 0x00) are not counted: senders may use a lone 0x00 to flush a receiver. */
static inline int fa_proto_decoder_push(fa_proto_decoder *d, uint8_t byte, fa_msg *out)
{
    int r;
    if (byte != 0x00) {
        d->frame_len = 0;
        if (d->overflow) return 0;
        if (d->len >= sizeof d->buf - 1) { d->overflow = 1; return 0; }
        d->buf[d->len++] = byte;
        return 0;
    }
    if (d->overflow) {
        d->overflow = 0;
        d->len = 0;
        d->stats.oversize++;
        return 0;
    }
    if (d->len == 0) return 0;
    r = fa_proto_decode_frame(d->buf, d->len, out);
    d->frame_len = d->len;
    d->len = 0;
    switch (r) {
    case FA_PROTO_OK: d->stats.frames_ok++; return 1;
    case FA_PROTO_ERUNT: d->stats.runt++; break;
    case FA_PROTO_ECRC: d->stats.bad_crc++; break;
    case FA_PROTO_ECOBS: d->stats.bad_cobs++; break;
    case FA_PROTO_EVERSION:
        d->stats.bad_version++;
        /* the version byte follows the first COBS code byte unless the payload starts with 0 */
        d->last_bad_version = d->buf[0] > 1 ? d->buf[1] : 0;
        break;
    case FA_PROTO_ETYPE: d->stats.bad_type++; break;
    case FA_PROTO_EOVERSIZE: d->stats.oversize++; break;
    default: d->stats.bad_length++; break;
    }
    d->frame_len = 0;
    return 0;
}

/* Take up to n bytes; stops after the first complete message.  Returns 1 when *out holds
 * a message; *used tells how many bytes were consumed (feed the rest next time).  The
 * same as pushing the bytes one at a time, with each run of frame bytes copied in one
 * loop. */
static inline int fa_proto_decoder_feed(fa_proto_decoder *d, const uint8_t *data, size_t n, size_t *used,
                                        fa_msg *out)
{
    const uint8_t *p = data, *end = data + n;
    while (p < end) {
        if (*p != 0x00) {
            uint8_t *b = d->buf + d->len, *b_end = d->buf + sizeof d->buf - 1;
            d->frame_len = 0;
            if (d->overflow) {   /* skip to the delimiter */
                while (p < end && *p != 0x00) p++;
                continue;
            }
            while (p < end && *p != 0x00) {
                if (b == b_end) { d->overflow = 1; break; }
                *b++ = *p++;
            }
            d->len = (size_t)(b - d->buf);
            continue;
        }
        p++;
        if (fa_proto_decoder_push(d, 0x00, out)) {
            *used = (size_t)(p - data);
            return 1;
        }
    }
    *used = n;
    return 0;
}

#endif /* FLEXARM_PROTOCOL_H */

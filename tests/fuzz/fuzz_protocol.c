/* SPDX-License-Identifier: GPL-3.0-or-later */
/* fuzz_protocol.c - libFuzzer harness: the protocol decoder (include/flexarm/protocol.h).
 *
 * The input is a byte stream as a serial line delivers it.  Invariants:
 *   - the decoder's buffer never overflows, and every delimited non-empty frame is counted
 *     exactly once, as decoded or as dropped for a reason;
 *   - round trip: every decoded message encodes again, and that frame decodes to the same
 *     message;
 *   - strictness: an accepted frame is the canonical encoding of its message, byte for byte
 *     (no second spelling of a message is accepted), except for the HELLO names' bytes after
 *     their terminators, which carry no meaning;
 *   - decoded fields are in range (n_inter <= FA_PROTO_MAX_INTER, a terminated name). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "flexarm/protocol.h"

#define CHECK(c)                                                                                                      \
    do {                                                                                                              \
        if (!(c)) { fprintf(stderr, "fuzz_protocol: invariant failed: %s (line %d)\n", #c, __LINE__); abort(); }      \
    } while (0)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int same_msg(const fa_msg *a, const fa_msg *b)
{
    /* parse sets the fields of the message's type only: compare those, through their
     * serialised bytes (every field is on the wire, floats bit for bit) */
    uint8_t pa[FA_PROTO_MAX_PAYLOAD], pb[FA_PROTO_MAX_PAYLOAD];
    size_t na = fa_proto_serialise(a, pa), nb = fa_proto_serialise(b, pb);
    return a->type == b->type && a->seq == b->seq && na == nb && na > 0 && !memcmp(pa, pb, na);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fa_proto_decoder d;
    fa_msg m, m2;
    uint8_t enc[FA_PROTO_MAX_FRAME];
    uint32_t frames = 0, ok = 0;
    size_t run = 0;
    int overflow = 0;
    fa_proto_decoder_init(&d);
    for (size_t i = 0; i < size; i++) {
        uint8_t b = data[i];
        if (b) {
            run++;
            if (run > sizeof d.buf - 1) overflow = 1;
        } else {
            if (run) frames++;
            run = 0;
        }
        int got = fa_proto_decoder_push(&d, b, &m);
        CHECK(d.len < sizeof d.buf);
        if (b == 0x00) overflow = 0;
        if (!got) continue;
        ok++;
        CHECK(!overflow);
        CHECK(d.frame_len > 0 && d.frame_len < sizeof d.buf);
        if (m.type == FA_MSG_SAMPLE) CHECK(m.u.sample.n_inter <= FA_PROTO_MAX_INTER);
        if (m.type == FA_MSG_HELLO) CHECK(memchr(m.u.hello.name, '\0', sizeof m.u.hello.name) != NULL);
        if (m.type == FA_MSG_HELLO) CHECK(memchr(m.u.hello.design_name, '\0', sizeof m.u.hello.design_name) != NULL);
        size_t n = fa_proto_encode(&m, enc, sizeof enc);
        CHECK(n > 1 && n <= FA_PROTO_MAX_FRAME && enc[n - 1] == 0x00);
        CHECK(fa_proto_decode_frame(enc, n - 1, &m2) == FA_PROTO_OK);
        CHECK(same_msg(&m, &m2));
        if (m.type != FA_MSG_HELLO) {
            CHECK(n - 1 == d.frame_len);
            CHECK(!memcmp(enc, d.buf, n - 1));
        } else CHECK(n - 1 == d.frame_len);
    }
    CHECK(d.stats.frames_ok == ok);
    CHECK(ok + fa_proto_dropped(&d.stats) == frames);
    return 0;
}

/* SPDX-License-Identifier: GPL-3.0-or-later */
/* spsc_ring.h - a bounded single-producer single-consumer ring of fixed-size slots.
 *
 * The producer (a real-time loop) never blocks and never allocates: a full ring refuses
 * the element and the caller counts it.  The consumer is one other thread.  The indices
 * are free-running unsigned longs, published with the GCC/Clang __atomic builtins
 * (release on the store of an index, acquire on the load of the other side's): C11
 * <stdatomic.h> is not C99, and these builtins are what the trace writer in
 * rig_session.c already uses.  The storage is the caller's (slots * size bytes). */
#ifndef FLEXARM_SPSC_RING_H
#define FLEXARM_SPSC_RING_H

#include <stddef.h>
#include <string.h>

typedef struct {
    unsigned char *slots;
    size_t size;                 /* bytes per element */
    unsigned long cap;           /* elements */
    unsigned long head;          /* written by the producer */
    unsigned long tail;          /* written by the consumer */
} fa_spsc_ring;

static inline void fa_spsc_init(fa_spsc_ring *r, void *storage, size_t size, unsigned long cap)
{
    r->slots = (unsigned char *)storage;
    r->size = size;
    r->cap = cap;
    r->head = r->tail = 0;
}

/* Producer: 0 pushed, -1 full (nothing written). */
static inline int fa_spsc_push(fa_spsc_ring *r, const void *elem)
{
    unsigned long head = r->head, tail = __atomic_load_n(&r->tail, __ATOMIC_ACQUIRE);
    if (head - tail >= r->cap) return -1;
    memcpy(r->slots + (head % r->cap) * r->size, elem, r->size);
    __atomic_store_n(&r->head, head + 1, __ATOMIC_RELEASE);
    return 0;
}

/* Consumer: 1 popped into elem, 0 empty. */
static inline int fa_spsc_pop(fa_spsc_ring *r, void *elem)
{
    unsigned long tail = r->tail, head = __atomic_load_n(&r->head, __ATOMIC_ACQUIRE);
    if (tail == head) return 0;
    memcpy(elem, r->slots + (tail % r->cap) * r->size, r->size);
    __atomic_store_n(&r->tail, tail + 1, __ATOMIC_RELEASE);
    return 1;
}

#endif

/* ocr_buffer.c — the OCR double buffer of Timers 1 and 4 (see ocr_buffer.h).
 *
 * simavr keeps one write handler per I/O address; the timer registered its own on each
 * OCRnxL (the high byte has none: the core stores it). Both are taken over here and
 * the timer's is called when the buffered value is due. simavr's handler re-times the
 * compare only when the 16-bit value it sees changed, and it compares after the high
 * byte is already in place, so a value that differs only in its high byte is handed
 * over as low ^ 1 first, then the value (the pin sees neither change apart: both land
 * within a few cycles of BOTTOM, while the pulse has just risen). */
#include "ocr_buffer.h"

#include <simavr/avr_timer.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#define TIMERS 2

typedef struct comp_buf {
    struct timer_buf *timer;
    int index;
    avr_io_write_t handler; /* simavr's, on the low byte */
    void *handler_param;
    bool pending;
    uint16_t value;
    avr_cycle_count_t written; /* cycle of the pending write */
} comp_buf_t;

typedef struct timer_buf {
    struct ocr_buffer *owner;
    avr_timer_t *timer;
    uint8_t temp; /* the TEMP byte: the high byte of the next 16-bit write */
    /* at_bottom is due: one per timer, since simavr keys its cycle timers by callback
     * and parameter, and registering again would move a due commit a period later */
    bool scheduled;
    comp_buf_t comp[AVR_TIMER_COMP_COUNT];
} timer_buf_t;

struct ocr_buffer {
    avr_t *avr;
    timer_buf_t t[TIMERS];
    ocr_write_fn on_write;
    void *ctx;
};

static avr_timer_t *find_timer(avr_t *avr, char name)
{
    for (avr_io_t *io = avr->io_port; io; io = io->next)
        if (io->kind && strcmp(io->kind, "timer") == 0 && ((avr_timer_t *)io)->name == name)
            return (avr_timer_t *)io;
    return NULL;
}

/* Into simavr's compare register now (see the file comment for the low ^ 1). */
static void commit(avr_t *avr, comp_buf_t *c, uint16_t v)
{
    avr_timer_comp_t *tc = &c->timer->timer->comp[c->index];
    uint16_t now = (uint16_t)(avr->data[tc->r_ocr] | avr->data[tc->r_ocrh] << 8);
    avr->data[tc->r_ocrh] = (uint8_t)(v >> 8);
    if (now != v && (now & 0xff) == (v & 0xff))
        c->handler(avr, tc->r_ocr, (uint8_t)(v ^ 1u), c->handler_param);
    c->handler(avr, tc->r_ocr, (uint8_t)v, c->handler_param);
}

static bool buffered(const avr_timer_t *t)
{
    return t->wgm_op_mode_kind == avr_timer_wgm_fast_pwm && t->tov_cycles > 1;
}

static avr_cycle_count_t next_bottom(const avr_timer_t *t)
{
    return t->tov_base + t->tov_cycles;
}

/* A cycle after each BOTTOM while a write waits: what was written before it is due. */
static avr_cycle_count_t at_bottom(avr_t *avr, avr_cycle_count_t when, void *param)
{
    (void)when;
    timer_buf_t *tb = param;
    bool waiting = false;
    for (int i = 0; i < AVR_TIMER_COMP_COUNT; i++) {
        comp_buf_t *c = &tb->comp[i];
        if (!c->pending)
            continue;
        if (c->written <= tb->timer->tov_base || !buffered(tb->timer)) {
            c->pending = false;
            commit(avr, c, c->value);
        } else {
            waiting = true; /* written after this BOTTOM: the next one */
        }
    }
    tb->scheduled = waiting && buffered(tb->timer);
    return tb->scheduled ? next_bottom(tb->timer) + 1 : 0;
}

static void write_high(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)avr; (void)addr;
    ((comp_buf_t *)param)->timer->temp = v;
}

static void write_low(avr_t *avr, avr_io_addr_t addr, uint8_t v, void *param)
{
    (void)addr;
    comp_buf_t *c = param;
    timer_buf_t *tb = c->timer;
    uint16_t value = (uint16_t)(tb->temp << 8 | v);
    if (tb->owner->on_write)
        tb->owner->on_write(tb->owner->ctx, tb->timer->name, c->index, value, avr->cycle);
    if (!buffered(tb->timer)) {
        c->pending = false;
        commit(avr, c, value);
        return;
    }
    c->value = value;
    c->written = avr->cycle;
    c->pending = true;
    if (!tb->scheduled) {
        tb->scheduled = true;
        avr_cycle_timer_register(avr, next_bottom(tb->timer) + 1 - avr->cycle, at_bottom, tb);
    }
}

static int take_over(avr_t *avr, comp_buf_t *c, const avr_timer_comp_t *tc)
{
    int lo = AVR_DATA_TO_IO(tc->r_ocr), hi = AVR_DATA_TO_IO(tc->r_ocrh);
    if (!tc->r_ocrh || lo < 0 || hi < 0 || lo >= MAX_IOs || hi >= MAX_IOs || !avr->io[lo].w.c ||
        avr->io[hi].w.c)
        return -1; /* not the layout this was written for */
    c->handler = avr->io[lo].w.c;
    c->handler_param = avr->io[lo].w.param;
    avr->io[lo].w.c = write_low;
    avr->io[lo].w.param = c;
    avr->io[hi].w.c = write_high;
    avr->io[hi].w.param = c;
    return 0;
}

ocr_buffer_t *ocr_buffer_attach(avr_t *avr, ocr_write_fn on_write, void *ctx)
{
    static const char names[TIMERS] = {'1', '4'};
    ocr_buffer_t *b = calloc(1, sizeof *b);
    if (!b)
        return NULL;
    b->avr = avr;
    b->on_write = on_write;
    b->ctx = ctx;
    for (int k = 0; k < TIMERS; k++) {
        timer_buf_t *tb = &b->t[k];
        tb->owner = b;
        tb->timer = find_timer(avr, names[k]);
        if (!tb->timer) {
            free(b);
            return NULL;
        }
        for (int i = 0; i < AVR_TIMER_COMP_COUNT; i++) {
            tb->comp[i] = (comp_buf_t){.timer = tb, .index = i};
            if (tb->timer->comp[i].r_ocr && take_over(avr, &tb->comp[i], &tb->timer->comp[i]) < 0) {
                free(b);
                return NULL;
            }
        }
    }
    return b;
}

void ocr_buffer_free(ocr_buffer_t *b) { free(b); }

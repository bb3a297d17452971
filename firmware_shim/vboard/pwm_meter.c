/* pwm_meter.c — pulse widths from pin edges (see pwm_meter.h).
 *
 * A change is reported when a width differs from the last reported one by more than
 * 8 cycles (0.5 µs): simavr lands an edge between instructions, up to ~5 cycles late,
 * and that jitter must not report; widths are whole microseconds (16 cycles) apart. */
#include "pwm_meter.h"

#include <simavr/avr_ioport.h>
#include <stdlib.h>

#define CHANGE_CYCLES 8u

typedef struct pin_hook {
    struct pwm_meter *meter;
    int channel;
} pin_hook_t;

struct pwm_meter {
    avr_t *avr;
    pwm_channel_t ch[PWM_CHANNELS];
    pin_hook_t hooks[PWM_CHANNELS];
    pwm_change_fn on_change;
    void *ctx;
};

static void on_edge(struct avr_irq_t *irq, uint32_t value, void *param)
{
    (void)irq;
    pin_hook_t *h = param;
    pwm_meter_t *m = h->meter;
    pwm_channel_t *c = &m->ch[h->channel];
    if (value) {
        /* the first rise of a pulse: a commit of the OCR buffer reconfigures simavr's
         * timer, which raises the pin again a few cycles into a pulse already high */
        if (c->rise_cycle == 0)
            c->rise_cycle = m->avr->cycle;
        return;
    }
    if (c->rise_cycle == 0)
        return;
    uint32_t width = (uint32_t)(m->avr->cycle - c->rise_cycle);
    avr_cycle_count_t rise = c->rise_cycle;
    c->rise_cycle = 0;
    c->pulses++;
    c->width_cycles = width;
    /* the PWM's period as an ESC sees it (490 Hz: ICR1/ICR4 + 1 timer ticks) */
    c->period_cycles = c->last_rise_cycle ? (uint32_t)(rise - c->last_rise_cycle) : 0;
    c->last_rise_cycle = rise;
    uint32_t diff = width > c->reported_cycles ? width - c->reported_cycles
                                                : c->reported_cycles - width;
    if (diff > CHANGE_CYCLES) {
        c->reported_cycles = width;
        if (m->on_change)
            m->on_change(m->ctx, h->channel, rise, width);
    }
}

pwm_meter_t *pwm_meter_attach(avr_t *avr, pwm_change_fn on_change, void *ctx)
{
    static const struct { char port; int pin; } pins[PWM_CHANNELS] = {
        {'B', 6}, {'B', 5}, {'H', 5}, {'H', 4}};
    pwm_meter_t *m = calloc(1, sizeof *m);
    if (!m)
        return NULL;
    m->avr = avr;
    m->on_change = on_change;
    m->ctx = ctx;
    for (int i = 0; i < PWM_CHANNELS; i++) {
        m->hooks[i] = (pin_hook_t){m, i};
        avr_irq_t *irq = avr_io_getirq(avr, AVR_IOCTL_IOPORT_GETIRQ(pins[i].port),
                                       IOPORT_IRQ_PIN0 + pins[i].pin);
        if (!irq) {
            free(m);
            return NULL;
        }
        avr_irq_register_notify(irq, on_edge, &m->hooks[i]);
    }
    return m;
}

const pwm_channel_t *pwm_meter_channel(const pwm_meter_t *m, int channel)
{
    return &m->ch[channel];
}

void pwm_meter_free(pwm_meter_t *m) { free(m); }

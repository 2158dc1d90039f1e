/* Where things are along the deck, shared by the engine's loops: the road and the tabulated
 * modes between their samples (cubic Hermite), the analytic modes by recurrence, a vehicle's
 * reference point from its motion segments, the bridge's outputs. Units are SI. */
#ifndef VBI_PLACES_H
#define VBI_PLACES_H

#include <math.h>

#include "vbi.h"

static const double PI = 3.14159265358979323846;

/* Cubic Hermite interpolation of values a and slopes b at the ends of a piece h long, at
 * s = 0..1 along it: the value and its derivative along x. */
static inline void hermite(double s, double h, double a0, double b0, double a1, double b1,
                    double *value, double *slope) {
    double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = s * (1 - s) * (1 - s);
    double h01 = s * s * (3 - 2 * s), h11 = s * s * (s - 1);
    double d00 = 6 * s * (s - 1), d10 = (1 - s) * (1 - 3 * s), d11 = s * (3 * s - 2);
    *value = h00 * a0 + h10 * h * b0 + h01 * a1 + h11 * h * b1;
    *slope = d00 * (a0 - a1) / h + d10 * b0 + d11 * b1;
}

static inline void road_at(const vbi_road *road, double x, double *height, double *slope) {
    *height = 0.0;
    *slope = 0.0;
    if (road->n < 2) return;
    double u = (x - road->x_start) / road->dx;
    long j = (long)floor(u);
    if (j < 0 || j >= road->n - 1) return;
    hermite(u - (double)j, road->dx, road->r[j], road->s[j], road->r[j + 1], road->s[j + 1],
            height, slope);
}

/* The tabulated modes at x, into phi and dphi (n each). The node interval is searched from
 * the one this contact was in last: a wheel moves a fraction of an element per step. */
static inline void tabulated_at(const vbi_bridge *b, double x, long *element, double *phi,
                         double *dphi) {
    long j = *element;
    while (j > 0 && x < b->nodes[j]) --j;
    while (j < b->n_nodes - 2 && x > b->nodes[j + 1]) ++j;
    *element = j;
    const double h = b->nodes[j + 1] - b->nodes[j], s = (x - b->nodes[j]) / h;
    const double h00 = (1 + 2 * s) * (1 - s) * (1 - s), h10 = h * s * (1 - s) * (1 - s);
    const double h01 = s * s * (3 - 2 * s), h11 = h * s * s * (s - 1);
    const double d00 = 6 * s * (s - 1) / h, d10 = (1 - s) * (1 - 3 * s), d11 = s * (3 * s - 2);
    const double *w0 = b->w + j * b->n_modes, *w1 = w0 + b->n_modes;
    const double *t0 = b->theta + j * b->n_modes, *t1 = t0 + b->n_modes;
    for (long i = 0; i < b->n_modes; ++i) {
        phi[i] = h00 * w0[i] + h10 * t0[i] + h01 * w1[i] + h11 * t1[i];
        dphi[i] = d00 * (w0[i] - w1[i]) + d10 * t0[i] + d11 * t1[i];
    }
}

/* The analytic modes from sin and cos of the first one's phase (Chebyshev recurrence). */
static inline void analytic_at(const vbi_bridge *b, double sin1, double cos1, double *phi,
                        double *dphi) {
    const double wave = PI / (b->x_right - b->x_left);
    double s_prev = 0.0, s = sin1, c_prev = 1.0, c = cos1;
    for (long i = 0; i < b->n_modes; ++i) {
        phi[i] = b->scale * s;
        dphi[i] = b->scale * (double)(i + 1) * wave * c;
        const double s_next = 2 * cos1 * s - s_prev, c_next = 2 * cos1 * c - c_prev;
        s_prev = s;
        s = s_next;
        c_prev = c;
        c = c_next;
    }
}

/* The reference point's position, speed and acceleration at t from the motion segments. */
static inline void motion_at(const vbi_vehicle *v, long *segment, double t, double *u,
                             double *speed, double *accel) {
    while (*segment + 1 < v->n_segments && t >= v->segments[4 * (*segment + 1)]) ++*segment;
    while (*segment > 0 && t < v->segments[4 * *segment]) --*segment;
    const double *seg = v->segments + 4 * *segment, T = t - seg[0];
    *u = seg[1] + seg[2] * T + 0.5 * seg[3] * T * T;
    *speed = seg[2] + seg[3] * T;
    *accel = seg[3];
}

/* Once per run, on the analytic bridge: each of a vehicle's K contacts' phase from the first
 * one's, as cos and sin, from its contact offsets (m). */
static inline void contact_shifts(const vbi_bridge *b, const vbi_vehicle *v, long K,
                                  const double *offsets, double *cos_shift, double *sin_shift) {
    const double wave = PI / (b->x_right - b->x_left);
    for (long k = 0; k < K; ++k) {
        const double shift = wave * v->direction * (offsets[k] - offsets[0]);
        cos_shift[k] = cos(shift);
        sin_shift[k] = sin(shift);
    }
}

/* Where a vehicle's K contacts are at t and what is under them, as its contact data hold it
 * (its manifest's layout): into xi the K positions (m), then the K on-bridge flags (1 or 0);
 * into speed the speed u' (m/s, signed), then the acceleration forward (m/s^2); into r the
 * road inputs (r_k, dr_k per contact) and, on the analytic bridge, into phase sin and cos of
 * the first contact's phase. The mode shapes at the contacts follow from these (analytic_at
 * from the phase by angle addition, tabulated_at from xi). segment is the motion segment
 * last used. */
static inline void contact_places(const vbi_bridge *b, const vbi_road *road,
                                  const vbi_vehicle *v, long K, const double *offsets,
                                  long *segment, double t, double *xi, double *speed,
                                  double *r, double *phase) {
    double u, *on = xi + K, accel;
    motion_at(v, segment, t, &u, speed, &accel);
    speed[1] = v->direction * accel;  /* forward, for the load transfer */
    phase[0] = 0.0;
    phase[1] = 1.0;
    if (!b->tabulated) {
        const double wave = PI / (b->x_right - b->x_left);
        const double angle = wave * (u + v->direction * offsets[0] - b->x_left);
        phase[0] = sin(angle);
        phase[1] = cos(angle);
    }
    for (long k = 0; k < K; ++k) {
        xi[k] = u + v->direction * offsets[k];
        on[k] = b->x_left <= xi[k] && xi[k] <= b->x_right;
        road_at(road, xi[k], &r[2 * k], &r[2 * k + 1]);
    }
}

/* Where a step of length dt from t to end is split around the events (times the state
 * derivative jumps, ascending): a bridging piece 2e-6 dt long across each, so RK4 never
 * straddles a jump. The pieces' starts into at and their lengths into h (at most
 * 2 n_events + 1 of each); returns their number. The first piece starts at t; the last ends
 * at end, exactly, since its start is at least end / 2. */
static inline long step_pieces(const double *events, long n_events, double dt, double t,
                               double end, double *at, double *h) {
    const double gap = 1e-6 * dt;
    double from = t;
    long m = 0;
    for (long e = 0; e < n_events; ++e) {
        /* the events of other steps, sooner than fmax and fmin would tell */
        if (events[e] - gap >= end) break;
        if (events[e] + gap <= from) continue;
        const double lo = fmax(from, events[e] - gap), hi = fmin(end, events[e] + gap);
        if (hi <= from || lo >= end) continue;
        if (lo > from) {
            at[m] = from;
            h[m++] = lo - from;
        }
        at[m] = lo;
        h[m++] = hi - lo;
        from = hi;
    }
    if (from < end) {
        at[m] = from;
        h[m++] = end - from;
    }
    return m;
}

/* The largest of each workspace size (arguments, results, integer and real work) that the
 * emitted functions ask for, into into[4]. */
static inline void grow(vbi_int *into, vbi_work work) {
    vbi_int size[4];
    work(&size[0], &size[1], &size[2], &size[3]);
    for (int i = 0; i < 4; ++i)
        if (size[i] > into[i]) into[i] = size[i];
}

/* The bridge outputs D eta + A eta'' into y. */
static inline void bridge_outputs(const vbi_bridge *b, const double *eta, const double *eta_dd,
                           double *y) {
    for (long j = 0; j < b->n_out; ++j) {
        double sum = 0.0;
        const double *d = b->out_disp + j * b->n_modes, *a = b->out_acc + j * b->n_modes;
        for (long i = 0; i < b->n_modes; ++i) sum += d[i] * eta[i] + a[i] * eta_dd[i];
        y[j] = sum;
    }
}

#endif /* VBI_PLACES_H */

/*
 * bt-seek on board: the flight around the tree (see bt_seek_flight.h). Portable C99: the firmware
 * app and the simulated drone both run this file.
 */
#include <string.h>

#include "bt_seek_flight.h"

#define RAD2DEG (180.0f / 3.14159265358979f)

void bt_seek_flight_defaults(bt_seek_flight *f, uint32_t period_ms, uint32_t max_time_ms)
{
    f->period_ms = period_ms;
    f->max_time_ms = max_time_ms;
    f->sensor_timeout_ms = 3000;
    f->min_vbat = 3.1f;
    f->land_velocity = 0.3f;
    f->phase = BT_PHASE_IDLE;
    f->end = BT_END_NONE;
    f->state = BT_STATE_LANDED;
    f->status = BT_INVALID;
    f->action = f->decision = -1;
    f->ticks = f->decisions = 0;
    f->z_from = f->z_to = 0;
    f->z_rate = 1;
    f->vbat_n = f->vbat_head = 0;
    f->drone = 0;
    f->heard = f->told = 0;
    f->declared_ms = 0;
    f->heard_packets = f->bad_packets = 0;
}

static float z_now(const bt_seek_flight *f, uint32_t now)
{
    float dz = f->z_to - f->z_from;
    float step = f->z_rate * (float)(now - f->z_t0_ms) * 1e-3f;
    if (fabsf(dz) <= step) {
        return f->z_to;
    }
    return dz > 0 ? f->z_from + step : f->z_from - step;
}

static void ramp(bt_seek_flight *f, uint32_t now, float target, float rate)
{
    f->z_from = z_now(f, now);
    f->z_to = target;
    f->z_rate = rate > 1e-3f ? rate : 1e-3f;
    f->z_t0_ms = now;
    f->ramp_done = 0;
}

static void take_off(bt_seek_flight *f, uint32_t now, float height, float velocity)
{
    ramp(f, now, height, velocity);
    f->state = BT_STATE_CLIMBING;
}

static void land(bt_seek_flight *f, uint32_t now, float velocity)
{
    if (f->state == BT_STATE_LANDED) {
        return;
    }
    f->vx = f->vy = f->yaw_rate = 0;
    ramp(f, now, 0, velocity);
    f->state = BT_STATE_LANDING;
}

static void set_velocity(bt_seek_flight *f, float vx, float vy, float yaw_rate)
{
    if (f->state == BT_STATE_CLIMBING || f->state == BT_STATE_FLYING) {
        f->vx = vx;
        f->vy = vy;
        f->yaw_rate = yaw_rate;
    }
}

/* the crazyflie world's _update_state; 1 when the motors are to stop now */
static int update_state(bt_seek_flight *f, uint32_t now, float z)
{
    if ((f->state == BT_STATE_CLIMBING || f->state == BT_STATE_LANDING) && !f->ramp_done && z_now(f, now) == f->z_to) {
        f->ramp_done = 1;
        f->ramp_done_ms = now;
    }
    if (f->state == BT_STATE_CLIMBING && f->ramp_done) {
        if (z >= 0.85f * f->z_to || now - f->ramp_done_ms > 2000) {
            f->state = BT_STATE_FLYING;
        }
    } else if (f->state == BT_STATE_LANDING && f->ramp_done) {
        if (z < 0.05f || now - f->ramp_done_ms > 2000) {
            f->state = BT_STATE_LANDED;
            return 1;
        }
    }
    return 0;
}

static void end_run(bt_seek_flight *f, uint32_t now, uint8_t why)
{
    f->end = why;
    f->vx = f->vy = f->yaw_rate = 0;
    if (f->state == BT_STATE_LANDED) {
        f->phase = BT_PHASE_DONE;
    } else {
        land(f, now, f->land_velocity);
        f->phase = BT_PHASE_LANDING;
    }
}

void bt_seek_flight_start(bt_seek_flight *f, uint64_t seed, uint32_t now_ms)
{
    bt_seek_init(&f->tree, seed);
    f->tree.team.drone = f->drone;  /* its own packets are not heard (the streams stay drone 0's: seed + K) */
    f->phase = BT_PHASE_RUNNING;
    f->end = BT_END_NONE;
    f->state = BT_STATE_LANDED;
    f->has_flown = 0;
    f->status = BT_INVALID;
    f->action = f->decision = -1;
    f->t0_ms = now_ms;
    f->ticks = f->decisions = 0;
    f->z_from = f->z_to = 0;
    f->z_t0_ms = now_ms;
    f->ramp_done = 0;
    f->vx = f->vy = f->yaw_rate = 0;
    f->last_arrival_ms = now_ms;
    f->vbat_n = f->vbat_head = 0;
    f->heard = f->told = 0;
    f->declared_ms = 0;
    f->heard_packets = f->bad_packets = 0;
    f->shared_heard = f->shared_told = 0;
    f->now_ms = 0;
}

static int vbat_low(bt_seek_flight *f, uint32_t now, float vbat)
{
    uint32_t k, n = 0;
    float total = 0;
    f->vbat[f->vbat_head] = vbat;
    f->vbat_ms[f->vbat_head] = now;
    f->vbat_head = (f->vbat_head + 1) % BT_VBAT_SAMPLES;
    if (f->vbat_n < BT_VBAT_SAMPLES) {
        f->vbat_n += 1;
    }
    for (k = 0; k < f->vbat_n; k++) {
        if (now - f->vbat_ms[k] <= 1000) {
            total += f->vbat[k];
            n += 1;
        }
    }
    return n > 0 && total / (float)n < f->min_vbat;
}

static void apply(bt_seek_flight *f, uint32_t now)
{
    uint8_t k;
    for (k = 0; k < f->cmd.n_ops; k++) {
        const bt_seek_op *op = &f->cmd.ops[k];
        switch (op->op) {
        case BT_OP_VELOCITY: set_velocity(f, (float)op->a, (float)op->b, (float)op->c); break;
        case BT_OP_STOP: set_velocity(f, 0, 0, 0); break;
        case BT_OP_TAKEOFF: take_off(f, now, (float)op->a, (float)op->b); break;
        case BT_OP_LAND: land(f, now, (float)op->a); break;
        default: break;  /* BT_OP_DECLARE: the tree's perception holds it */
        }
    }
}

uint8_t bt_seek_flight_step(bt_seek_flight *f, uint32_t now, const bt_seek_board *b, bt_seek_setpoint *sp)
{
    uint32_t t = now - f->t0_ms;
    int k;
    f->now_ms = t;
    sp->send = 0;
    sp->motors_off = 0;
    if (f->phase == BT_PHASE_IDLE) {
        return f->phase;
    }
    if (f->phase == BT_PHASE_DONE) {
        if (!b->run) {
            f->phase = BT_PHASE_IDLE;
        }
        return f->phase;
    }
    if (update_state(f, now, b->z)) {
        sp->motors_off = 1;
    }
    if (b->reading_new) {
        f->last_arrival_ms = now;
    }
    if (f->phase == BT_PHASE_RUNNING) {
        int low = vbat_low(f, now, b->vbat);
        if (!b->run) {
            end_run(f, now, BT_END_STOPPED);
        } else if (b->reading != b->reading || now - f->last_arrival_ms > f->sensor_timeout_ms) {
            end_run(f, now, BT_END_SENSOR);
        } else if (low) {
            end_run(f, now, BT_END_BATTERY);
        } else if (f->heard) {
            end_run(f, now, BT_END_TEAM_DECLARED);
        } else {
            bt_seek_inputs *in = &f->in;
            in->t_ns = (int64_t)t * 1000000;
            in->reading = (bt_real)b->reading;
            in->reading_new = b->reading_new;
            in->flying = f->state == BT_STATE_FLYING;
            in->landed = f->state == BT_STATE_LANDED;
            for (k = 0; k < BT_SEEK_BEAMS; k++) {
                in->ranges[k] = b->range_mm[k] >= 8000 ? (bt_real)NAN : (bt_real)b->range_mm[k] / (bt_real)1000;
            }
            in->x = (bt_real)b->x;
            in->y = (bt_real)b->y;
            in->z = (bt_real)b->z;
            in->yaw = (bt_real)b->yaw_deg / (bt_real)RAD2DEG;
            in->battery = (bt_real)NAN;
            f->status = bt_seek_tick(&f->tree, in, &f->cmd);
            f->ticks += 1;
            f->action = f->cmd.action;
            if (f->cmd.decision >= 0) {
                f->decision = f->cmd.decision;
                f->decisions += 1;
            }
            apply(f, now);
            if (f->state != BT_STATE_LANDED) {
                f->has_flown = 1;
            }
            if (f->tree.pc.declared && !f->declared_ms) {
                f->declared_ms = t > 0 ? t : 1;  /* tell the team from this tick */
            }
            if (f->tree.pc.declared && f->state == BT_STATE_LANDED) {
                f->end = BT_END_DECLARED;
                f->phase = BT_PHASE_DONE;
            } else if (f->status == BT_SUCCESS || f->status == BT_FAILURE) {
                end_run(f, now, f->status == BT_SUCCESS ? BT_END_TREE_SUCCESS : BT_END_TREE_FAILURE);
            } else if (f->has_flown && f->state == BT_STATE_LANDED) {
                f->end = BT_END_LANDED;
                f->phase = BT_PHASE_DONE;
            } else if (t >= f->max_time_ms) {
                end_run(f, now, BT_END_TIMEOUT);
            }
        }
    } else if (f->phase == BT_PHASE_LANDING && f->state == BT_STATE_LANDED) {
        f->phase = BT_PHASE_DONE;
    }
    if (f->state != BT_STATE_LANDED) {
        sp->send = 1;
        sp->vx = f->vx;
        sp->vy = f->vy;
        sp->yaw_rate_deg = f->yaw_rate * RAD2DEG;
        sp->z = z_now(f, now);
    }
    return f->phase;
}

int bt_seek_flight_hear(bt_seek_flight *f, const uint8_t *data, uint32_t len)
{
    if (data != 0 && len == BT_P2P_DECLARATION_BYTES && data[0] == BT_P2P_VERSION && data[2] == 1
            && data[3] == BT_P2P_DECLARED && data[1] != f->drone) {
        f->heard_packets += 1;
        if (f->phase == BT_PHASE_RUNNING && !f->tree.pc.declared) {
            f->heard = 1;
        }
        return 1;
    }
    /* a teammate's shares: the tree's team from the next tick, stamped with its arrival (this drone's run clock) */
    if (data != 0 && f->phase == BT_PHASE_RUNNING && len <= BT_SEEK_P2P_MAX
            && bt_seek_hear(&f->tree, (int64_t)f->now_ms * 1000000, data, (int32_t)len)) {
        f->shared_heard += 1;
        return 2;
    }
    f->bad_packets += 1;
    return 0;
}

uint32_t bt_seek_flight_tell(bt_seek_flight *f, uint8_t *buf, uint32_t cap)
{
    float t;
    uint32_t bits;
    if (buf != 0 && cap >= BT_SEEK_P2P_MAX && BT_SEEK_SHARES > 0 && f->phase == BT_PHASE_RUNNING
            && (!f->declared_ms || f->told >= BT_TELL_TIMES)) {
        f->shared_told += 1;
        return (uint32_t)bt_seek_share(&f->tree, buf);
    }
    if (!f->declared_ms || f->told >= BT_TELL_TIMES || f->end == BT_END_TEAM_DECLARED || buf == 0
            || cap < BT_P2P_DECLARATION_BYTES) {
        return 0;
    }
    t = (float)f->declared_ms / 1000.0f;
    memcpy(&bits, &t, sizeof bits);
    buf[0] = BT_P2P_VERSION;
    buf[1] = f->drone;
    buf[2] = 1;
    buf[3] = BT_P2P_DECLARED;
    buf[4] = (uint8_t)(bits & 0xFFu);
    buf[5] = (uint8_t)((bits >> 8) & 0xFFu);
    buf[6] = (uint8_t)((bits >> 16) & 0xFFu);
    buf[7] = (uint8_t)((bits >> 24) & 0xFFu);
    f->told += 1;
    return BT_P2P_DECLARATION_BYTES;
}

uint32_t bt_seek_flight_sizeof(void)
{
    return (uint32_t)sizeof(bt_seek_flight);
}

int32_t bt_seek_flight_get(const bt_seek_flight *f, int what)
{
    switch (what) {
    case 0: return f->phase;
    case 1: return f->end;
    case 2: return f->state;
    case 3: return f->status;
    case 4: return (int32_t)f->ticks;
    case 5: return (int32_t)f->decisions;
    case 6: return f->decision;
    case 7: return f->action;
    case 8: return (int32_t)f->heard_packets;
    case 9: return (int32_t)f->bad_packets;
    case 10: return f->told;
    case 11: return (int32_t)f->shared_heard;
    case 12: return (int32_t)f->shared_told;
    default: return -1;
    }
}

bt_seek_state *bt_seek_flight_tree(bt_seek_flight *f)
{
    return &f->tree;
}

/* A setting from a double: a value out of the field's range saturates, NaN keeps the current one (a cast of either
 * would be undefined behaviour). */
static uint32_t ms_of(double v, uint32_t keep)
{
    if (v != v) {
        return keep;
    }
    if (v <= 0.0) {
        return 0;
    }
    return v >= 4294967295.0 ? 0xFFFFFFFFu : (uint32_t)v;
}

static float float_of(double v, float keep)
{
    if (v != v) {
        return keep;
    }
    if (v > 3.0e38) {
        return 3.0e38f;
    }
    return v < -3.0e38 ? -3.0e38f : (float)v;
}

void bt_seek_flight_set_sensor_timeout_ms(bt_seek_flight *f, double v) { f->sensor_timeout_ms = ms_of(v, f->sensor_timeout_ms); }
void bt_seek_flight_set_min_vbat(bt_seek_flight *f, double v) { f->min_vbat = float_of(v, f->min_vbat); }
void bt_seek_flight_set_land_velocity(bt_seek_flight *f, double v) { f->land_velocity = float_of(v, f->land_velocity); }
void bt_seek_flight_set_max_time_ms(bt_seek_flight *f, double v) { f->max_time_ms = ms_of(v, f->max_time_ms); }
void bt_seek_flight_set_drone(bt_seek_flight *f, double v)
{
    f->drone = (v >= 0.0 && v <= 254.0) ? (uint8_t)v : f->drone;
    f->tree.team.drone = f->drone;
}

"""The hand-written C forms of the four behaviours whose Python is outside the subset C is derived from.

Every other built-in behaviour's C is derived from its Python (``bt_seek/engines/c/derive.py``, docs/onboard.md);
these keep a hand-written :class:`~bt_seek.CForm` while the subset has no lists: the authors' manoeuvres
(``paper._Timed``: a list of phases) and the fit (``strategies.py``: a least-squares fit in numpy, and the
behaviour that reads its keys, which must have the fit's C types).
Each mirrors the reference behaviour of the same name line for line. Durations are kept on the run's clock in
nanoseconds (``bt_ns_ends`` gives the reference's ``now >= end - 1e-9``); random draws come from the stream the
reference node draws from, in double precision. ``tests/test_c_engine.py`` drives each tree in C and in py_trees
with the same inputs and holds their statuses and commands equal, tick for tick.
"""

from __future__ import annotations

from bt_seek import CForm

# -- turning -----------------------------------------------------------------------------------------------

_TURN_TYPES = """
/* a turn towards a heading on the pose estimate (motion._Turning) */
typedef struct {
    bt_real target;
    int64_t start, limit;
} bt_turn;"""

_TURN_HELPERS = """
/* start_turn: aim at yaw + angle; give up after twice the turn's time at turn_rate, plus 1 s */
static void bt_turn_start(bt_turn *t, const bt_seek_ctx *c, double angle, bt_real turn_rate)
{
    t->target = bt_wrap((bt_real)((double)c->in->yaw + angle));
    t->start = c->in->t_ns;
    t->limit = bt_ns_strict(fabs(angle) / BT_RAD((double)turn_rate) * 2.0 + 1.0);
}

/* turn_step: one tick of the turn, proportional near the heading and capped at turn_rate; 1 when there */
static int bt_turn_step(const bt_turn *t, bt_seek_ctx *c, bt_real vx, bt_real vy, bt_real turn_rate,
                        bt_real turn_gain)
{
    bt_real err = bt_wrap(t->target - c->in->yaw);
    bt_real rate, yaw_rate;
    if (fabs(err) <= (bt_real)BT_RAD(1.0) || c->in->t_ns - t->start >= t->limit) {
        return 1;
    }
    rate = (bt_real)BT_RAD(turn_rate);
    yaw_rate = turn_gain * err;
    if (rate < yaw_rate) {
        yaw_rate = rate;
    }
    if (yaw_rate < -rate) {
        yaw_rate = -rate;
    }
    bt_cmd_velocity(c, vx, vy, yaw_rate);
    return 0;
}"""

# turn_then_go: one tick of the turn; once there, head off forward and succeed
_TURN_THEN_GO = """
    if (bt_turn_step(&st->turn, c, 0, 0, p->turn_rate, p->turn_gain)) {
        bt_cmd_velocity(c, p->fwd_velocity, 0, 0);
        return BT_SUCCESS;
    }
    return BT_RUNNING;"""

# -- the authors' manoeuvres (paper._Timed) ------------------------------------------------------------------

_PHASES = "int64_t start; int32_t n; int64_t ends[3]; bt_real cmd[3][3];"

_PHASE_HELPERS = """
/* paper._Timed: up to three (duration, velocity) phases; ends[k] is when phase k is over */
static void bt_phase(int64_t ends[3], bt_real cmd[3][3], int k, double *total, double seconds, bt_real vx,
                     bt_real vy, bt_real yaw_rate)
{
    *total += seconds;
    ends[k] = bt_ns_ends(*total);
    cmd[k][0] = vx;
    cmd[k][1] = vy;
    cmd[k][2] = yaw_rate;
}

static int8_t bt_phases_step(bt_seek_ctx *c, int64_t start, int32_t n, const int64_t ends[3],
                             bt_real cmd[3][3])
{
    int64_t elapsed = c->in->t_ns - start;
    int32_t k;
    for (k = 0; k < n; k++) {
        if (elapsed < ends[k]) {
            bt_cmd_velocity(c, cmd[k][0], cmd[k][1], cmd[k][2]);
            return BT_RUNNING;
        }
    }
    /* the last phase's motion carries on */
    bt_cmd_velocity(c, cmd[n - 1][0], cmd[n - 1][1], cmd[n - 1][2]);
    return BT_SUCCESS;
}"""

_PHASED_UPDATE = "return bt_phases_step(c, st->start, st->n, st->ends, st->cmd);"

PAPER_TUMBLE = CForm("PaperTumble", state=_PHASES, stream=("PaperTumble",), helpers=_PHASE_HELPERS, initialise="""
    /* the side first, then the angle, as the authors' script drew them */
    int left = bt_rng_random(&st->rng) <= 0.5;
    double angle = (double)p->max_angle * bt_rng_random(&st->rng);
    bt_real rate = (bt_real)BT_RAD((double)p->turn_rate);
    double total = 0;
    bt_phase(st->ends, st->cmd, 0, &total, angle / (double)p->turn_rate, 0, 0, left ? rate : -rate);
    bt_phase(st->ends, st->cmd, 1, &total, (double)p->tumble_time, p->fwd_velocity, 0, 0);
    st->n = 2;
    st->start = c->in->t_ns;""", update=_PHASED_UPDATE)

PAPER_AVOID = CForm("PaperAvoid", state=_PHASES, helpers=_PHASE_HELPERS, initialise="""
    /* the nearest beam in the authors' order (left, front, right, back), the first on a tie */
    static const int order[4] = {BT_BEAM_LEFT, BT_BEAM_FRONT, BT_BEAM_RIGHT, BT_BEAM_BACK};
    int k, beam = 0;
    bt_real best = (bt_real)INFINITY;
    bt_real v = p->strafe_velocity, rate = (bt_real)BT_RAD((double)p->turn_rate);
    double total = 0, turn = (double)p->ao_angle / (double)p->turn_rate;
    for (k = 0; k < 4; k++) {
        bt_real r = c->in->ranges[order[k]];
        r = bt_isnan(r) ? (bt_real)INFINITY : r;
        if (k == 0 || r < best) {
            best = r;
            beam = k;
        }
    }
    st->n = 3;
    if (beam == 0) {         /* left: strafe right, turn right */
        bt_phase(st->ends, st->cmd, 0, &total, (double)p->strafe_time, 0, -v, 0);
        bt_phase(st->ends, st->cmd, 1, &total, turn, 0, 0, -rate);
    } else if (beam == 1) {  /* front: back up, turn left */
        bt_phase(st->ends, st->cmd, 0, &total, (double)p->strafe_time, -v, 0, 0);
        bt_phase(st->ends, st->cmd, 1, &total, turn, 0, 0, rate);
    } else if (beam == 2) {  /* right: strafe left, turn left */
        bt_phase(st->ends, st->cmd, 0, &total, (double)p->strafe_time, 0, v, 0);
        bt_phase(st->ends, st->cmd, 1, &total, turn, 0, 0, rate);
    } else {                 /* behind: only forward */
        st->n = 1;
    }
    bt_phase(st->ends, st->cmd, st->n - 1, &total, (double)p->ao_time, p->fwd_velocity, 0, 0);
    st->start = c->in->t_ns;""", update=_PHASED_UPDATE)

# -- the strategies beyond the paper (strategies.py) --------------------------------------------------------
# The maths functions are called as (cos)(x): the double functions themselves, not <tgmath.h>'s macros,
# whose complex branches newlib's libm does not have.

# strategies._Facing: fail where initialise found nothing to face
_FACING = """
    if (!st->ok) {
        return BT_FAILURE;
    }""" + _TURN_THEN_GO

_ESTIMATE_KEYS = (("estimate_x", "bt_real", "0"), ("estimate_y", "bt_real", "0"), ("estimate_ok", "uint8_t", "0"))

# the estimator's sums per grid cell, in double (the Cortex-M4F does double precision in software)
_FIT_STATE = """int32_t seen; int32_t count; uint8_t started; double ox, oy, sr, srr;
    double sg[BT_FIT_MAX_CELLS]; double sgg[BT_FIT_MAX_CELLS]; double srg[BT_FIT_MAX_CELLS];"""

_FIT_TYPES = """
/* strategies.MAX_GRID_CELLS squared: the estimator's grid, its size fixed at export */
#define BT_FIT_MAX_CELLS 576"""

FIT_SOURCE = CForm("FitSource", state=_FIT_STATE, types=_FIT_TYPES,
                   keys=_ESTIMATE_KEYS, update="""
    /* strategies.FitSource: each new finite reading regressed on the field's shape from every grid cell */
    int32_t cells = p->grid_cells * p->grid_cells, k, best = 0;
    double half = (double)p->grid_half, step = 2.0 * (double)p->grid_half / (double)p->grid_cells;
    double x = (double)c->in->x, y = (double)c->in->y, v = (double)c->pc->signal, n, vr, best_err = 0;
    if (c->pc->readings == st->seen) {
        return BT_SUCCESS;
    }
    st->seen = c->pc->readings;
    if (!st->started) {
        st->ox = x;
        st->oy = y;
        st->started = 1;
    }
    st->count += 1;
    st->sr += v;
    st->srr += v * v;
    for (k = 0; k < cells; k++) {
        double cx = st->ox + ((double)(k % p->grid_cells) + 0.5) * step - half;
        double cy = st->oy + ((double)(k / p->grid_cells) + 0.5) * step - half;
        double d = (sqrt)((cx - x) * (cx - x) + (cy - y) * (cy - y)), g;
        if (p->fit_model == FITSOURCE_FIT_MODEL_LOG) {
            g = -(log10)(d > 1.0 ? d : 1.0);
        } else if (p->fit_model == FITSOURCE_FIT_MODEL_INVERSE) {
            g = 1.0 / (d * d + (double)p->fit_length * (double)p->fit_length);
        } else {
            g = (exp)(-d / (double)p->fit_length);
        }
        st->sg[k] += g;
        st->sgg[k] += g * g;
        st->srg[k] += v * g;
    }
    if (st->count < p->min_samples) {
        return BT_SUCCESS;
    }
    /* strategies.fit_error: the least squared error over the cells the readings rise towards */
    n = (double)st->count;
    vr = st->srr - st->sr * st->sr / n;
    for (k = 0; k < cells; k++) {
        double err;
        if ((double)p->fit_slope > 0.0) {  /* the coefficient given: only the offset fitted */
            double b = (double)p->fit_slope, se = st->sr - b * st->sg[k];
            err = (st->srr - 2.0 * b * st->srg[k] + b * b * st->sgg[k]) - se * se / n;
        } else {
            double vg = st->sgg[k] - st->sg[k] * st->sg[k] / n, cov = st->srg[k] - st->sr * st->sg[k] / n;
            err = vg > 1e-9 * st->sgg[k] && cov > 0.0 ? vr - cov * cov / vg : vr;  /* strategies.DEGENERATE */
        }
        if (k == 0 || err < best_err) {
            best_err = err;
            best = k;
        }
    }
    c->keys->estimate_x = (bt_real)(st->ox + ((double)(best % p->grid_cells) + 0.5) * step - half);
    c->keys->estimate_y = (bt_real)(st->oy + ((double)(best / p->grid_cells) + 0.5) * step - half);
    c->keys->estimate_ok = best_err < (1.0 - 0.01) * vr;  /* strategies.EXPLAINED */
    return BT_SUCCESS;""")

FACE_ESTIMATE = CForm("FaceEstimate", state="bt_turn turn; uint8_t ok;", types=_TURN_TYPES, helpers=_TURN_HELPERS,
                      keys=_ESTIMATE_KEYS, initialise="""
    double dx = (double)c->keys->estimate_x - (double)c->in->x, dy = (double)c->keys->estimate_y - (double)c->in->y;
    st->ok = c->keys->estimate_ok && (sqrt)(dx * dx + dy * dy) > (double)p->arrive_radius;
    if (st->ok) {
        bt_turn_start(&st->turn, c, (double)bt_wrap((bt_real)((atan2)(dy, dx) - (double)c->in->yaw)), p->turn_rate);
    }""", update=_FACING)

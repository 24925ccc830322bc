/*
 * bt-seek's C runtime: perception, the control nodes, the random streams and the helpers that
 * behaviours' C forms call. It is the same for every tree; the tree itself is in bt_seek_tree.c.
 *
 * Each control node mirrors its batch form in bt_seek/engines/batch.py (py_trees' semantics, rule
 * for rule) for one episode: a node initialises on a tick from any status but RUNNING, dangling
 * children are stopped and invalidated, a reactive composite starts again from its first child,
 * and a Selector stops the lower-priority children when a new one takes over.
 */
#include "bt_seek.h"

/* -- the children of a node ------------------------------------------------------------------- */
static int16_t child_at(int16_t i, int pos)
{
    int16_t c = (int16_t)(i + 1);
    while (pos-- > 0) {
        c = bt_seek_nodes[c].end;
    }
    return c;
}

static void invalidate(bt_seek_state *s, int16_t from, int16_t upto)
{
    int16_t k;
    for (k = from; k < upto; k++) {
        s->status[k] = BT_INVALID;
        s->current[k] = -1;
    }
}

/* invalidate the children of i at positions > after */
static void invalidate_after(bt_seek_state *s, int16_t i, int after)
{
    if (after + 1 < bt_seek_nodes[i].n_children) {
        invalidate(s, child_at(i, after + 1), bt_seek_nodes[i].end);
    }
}

/* a decorator that ends while its child still runs stops the child */
static void stop_running_child(bt_seek_state *s, int16_t i, int8_t out)
{
    int16_t child = (int16_t)(i + 1);
    if (out != BT_RUNNING && s->status[child] == BT_RUNNING) {
        invalidate(s, child, bt_seek_nodes[child].end);
    }
}

/* -- the tick: iterative, on a stack of BT_SEEK_DEPTH frames (the tree's depth, which the exporter computes) ---
 * Each control node is entered (enter) and told how the child it asked for ended (resume); each says which child
 * to tick next (its index) or that it is done (-1, its status in *out). No function calls itself. */
typedef struct {
    int16_t node;
    int16_t pos;                    /* the child being ticked, by position */
    int16_t child;                  /* ... and by index */
    int16_t previous;               /* a Selector's current child when it was entered */
} bt_frame;

static int8_t leaf_tick(bt_seek_state *s, bt_seek_ctx *c, int16_t i)
{
    const bt_seek_leaf *leaf = &bt_seek_leaves[bt_seek_nodes[i].leaf];
    void *params = (char *)s + leaf->params_offset;
    void *state = (char *)s + leaf->state_offset;
    c->node = i;
    if (s->status[i] != BT_RUNNING) {
        /* a start: the first counted decision leaf to start, in tree order, is the tick's decision */
        if (bt_seek_nodes[i].counts_decision && (c->cmd->decision_node < 0 || i < c->cmd->decision_node)) {
            c->cmd->decision_node = i;
        }
        if (leaf->initialise != 0) {
            leaf->initialise(c, params, state);
        }
    }
    return leaf->update(c, params, state);
}

static int16_t enter(bt_seek_state *s, bt_seek_ctx *c, bt_frame *f, int8_t *out)
{
    int16_t i = f->node;
    const bt_seek_node *node = &bt_seek_nodes[i];
    int8_t fresh = s->status[i] != BT_RUNNING;
    switch (node->kind) {
    case BT_KIND_LEAF:
        *out = leaf_tick(s, c, i);
        return -1;
    case BT_KIND_SUCCESS:
        *out = BT_SUCCESS;
        return -1;
    case BT_KIND_FAILURE:
        *out = BT_FAILURE;
        return -1;
    case BT_KIND_SEQUENCE:
        if (fresh) {
            invalidate_after(s, i, -1);
        }
        if (fresh || !node->memory) {
            s->current[i] = 0;
        }
        if (node->n_children == 0) {
            *out = BT_SUCCESS;
            return -1;
        }
        f->pos = s->current[i];
        f->child = child_at(i, f->pos);
        return f->child;
    case BT_KIND_SELECTOR:
        if (fresh) {
            s->current[i] = 0;
        }
        f->pos = 0;
        if (node->memory) {
            if (s->current[i] > 0) {
                invalidate(s, (int16_t)(i + 1), child_at(i, s->current[i]));
            }
            f->pos = s->current[i];
        }
        f->previous = s->current[i];
        if (f->pos >= node->n_children) {
            s->current[i] = (int16_t)(node->n_children - 1);
            *out = BT_FAILURE;
            return -1;
        }
        f->child = child_at(i, f->pos);
        return f->child;
    case BT_KIND_IF_THEN_ELSE:
        if (fresh) {
            invalidate_after(s, i, -1);
            s->current[i] = 0;
        }
        f->pos = s->current[i];  /* 0: the condition; 1 or 2: a branch */
        return child_at(i, f->pos);
    case BT_KIND_REPEAT:
    case BT_KIND_RETRY:
        if (fresh) {
            s->aux[i] = 0;
        }
        return (int16_t)(i + 1);
    case BT_KIND_TIMEOUT:
        if (fresh) {
            s->aux[i] = c->in->t_ns + bt_ns_ends(node->duration);
        }
        return (int16_t)(i + 1);
    default:  /* BT_KIND_MAP */
        return (int16_t)(i + 1);
    }
}

static int16_t resume(bt_seek_state *s, bt_seek_ctx *c, bt_frame *f, int8_t st, int8_t *out)
{
    int16_t i = f->node;
    const bt_seek_node *node = &bt_seek_nodes[i];
    int last = node->n_children - 1;
    switch (node->kind) {
    case BT_KIND_SEQUENCE:
        if (st != BT_SUCCESS) {
            if (!node->memory && f->pos < last) {
                invalidate_after(s, i, f->pos);
            }
            *out = st;
            return -1;
        }
        if (f->pos < last) {
            f->pos = (int16_t)(f->pos + 1);
            s->current[i] = f->pos;
            f->child = bt_seek_nodes[f->child].end;  /* the next sibling */
            return f->child;
        }
        *out = BT_SUCCESS;
        return -1;
    case BT_KIND_SELECTOR:
        if (st != BT_FAILURE && st != BT_INVALID) {
            s->current[i] = f->pos;
            if (f->previous != f->pos) {
                invalidate_after(s, i, f->pos);
            }
            *out = st;
            return -1;
        }
        if (f->pos < last) {
            f->pos = (int16_t)(f->pos + 1);
            f->child = bt_seek_nodes[f->child].end;
            return f->child;
        }
        s->current[i] = (int16_t)last;
        *out = BT_FAILURE;
        return -1;
    case BT_KIND_IF_THEN_ELSE:
        *out = st;
        if (f->pos == 0) {
            if (st == BT_SUCCESS) {
                s->current[i] = 1;
            } else if (st == BT_FAILURE && node->n_children == 3) {
                s->current[i] = 2;
            }
            if (s->current[i] >= 1) {
                f->pos = s->current[i];
                return child_at(i, f->pos);
            }
        }
        return -1;
    case BT_KIND_MAP:
        *out = node->map[st & 3];
        break;
    case BT_KIND_REPEAT:
        *out = BT_RUNNING;
        if (st == BT_FAILURE) {
            *out = BT_FAILURE;
        } else if (st == BT_SUCCESS) {
            s->aux[i] += 1;
            if (s->aux[i] == node->count) {
                *out = BT_SUCCESS;
            }
        }
        break;
    case BT_KIND_RETRY:
        *out = BT_RUNNING;
        if (st == BT_SUCCESS) {
            *out = BT_SUCCESS;
        } else if (st == BT_FAILURE) {
            s->aux[i] += 1;
            if (s->aux[i] >= node->count) {
                *out = BT_FAILURE;
            }
        }
        break;
    default:  /* BT_KIND_TIMEOUT */
        *out = st;
        if (st == BT_RUNNING && c->in->t_ns >= s->aux[i]) {
            *out = BT_FAILURE;
        }
        break;
    }
    stop_running_child(s, i, *out);  /* the decorators */
    return -1;
}

/* One tick of the tree from the root: its status. */
static int8_t tick_tree(bt_seek_state *s, bt_seek_ctx *c)
{
    bt_frame f[BT_SEEK_DEPTH];
    int top = 0;
    int8_t out = BT_INVALID;
    int16_t next;
    f[0].node = 0;
    next = enter(s, c, &f[0], &out);
    for (;;) {
        if (next >= 0) {
            top++;  /* below BT_SEEK_DEPTH: no path from the root is longer (the exporter's bound) */
            f[top].node = next;
            next = enter(s, c, &f[top], &out);
            continue;
        }
        s->status[f[top].node] = out;
        if (top == 0) {
            return out;
        }
        top--;
        next = resume(s, c, &f[top], out, &out);
    }
}

/* py_trees' tip(): a composite's is its current child's, a decorator's its child's while the child
 * is not INVALID, a node's own otherwise (if it is not INVALID). */
static int16_t tip(const bt_seek_state *s, int16_t i)
{
    for (;;) {
        const bt_seek_node *node = &bt_seek_nodes[i];
        int16_t own = s->status[i] != BT_INVALID ? i : -1;
        if (node->n_children == 0) {
            return own;
        }
        if (node->composite) {
            if (s->current[i] < 0) {
                return own;
            }
            i = child_at(i, s->current[i]);
        } else {
            if (s->status[i + 1] == BT_INVALID) {
                return own;
            }
            i = (int16_t)(i + 1);
        }
    }
}

/* -- perception -------------------------------------------------------------------------------- */
static int is_finite(bt_real x)
{
    return x == x && x - x == 0;
}

void bt_seek_sense(bt_seek_state *s, const bt_seek_inputs *in)
{
    bt_seek_perception *pc = &s->pc;
    bt_real x = in->reading;
    pc->signal = is_finite(x) ? x : BT_NAN;
    if (in->reading_new && is_finite(x)) {
        double total;
        pc->readings += 1;
#ifdef BT_SEEK_DOUBLE
        int32_t k, oldest;
        s->window_buf[pc->head] = x;
        pc->head = (pc->head + 1) % BT_SEEK_WINDOW;
        if (pc->count < BT_SEEK_WINDOW) {
            pc->count += 1;
        }
        /* the sum oldest first, as the reference sums its window: the same number, bit for bit */
        oldest = (pc->head - pc->count + BT_SEEK_WINDOW) % BT_SEEK_WINDOW;
        total = 0;
        for (k = 0; k < pc->count; k++) {
            total += s->window_buf[(oldest + k) % BT_SEEK_WINDOW];
        }
#else
        /* a running sum in double: exact for float32 readings within a factor 2^24 of each other,
         * so the same number as the reference's sum, in constant time */
        if (pc->count == BT_SEEK_WINDOW) {
            pc->sum -= (double)s->window_buf[pc->head];
        } else {
            pc->count += 1;
        }
        pc->sum += (double)x;
        s->window_buf[pc->head] = x;
        pc->head = (pc->head + 1) % BT_SEEK_WINDOW;
        total = pc->sum;
#endif
        pc->filtered = total / (double)pc->count;
        if (bt_isnan(pc->filtered_first)) {
            pc->filtered_first = pc->filtered;
        }
        if (bt_isnan(pc->filtered_min) || pc->filtered < pc->filtered_min) {
            pc->filtered_min = pc->filtered;
        }
    }
}

/* -- the tick ---------------------------------------------------------------------------------- */
int8_t bt_seek_decide(bt_seek_state *s, const bt_seek_inputs *in, bt_seek_command *cmd)
{
    bt_seek_ctx c;
    int16_t t;
    int8_t status;
    c.in = in;
    c.pc = &s->pc;
    c.keys = &s->keys;
    c.cmd = cmd;
    c.node = 0;
    c.team = &s->team;
    cmd->n_ops = 0;
    cmd->overflow = 0;
    cmd->has_velocity = cmd->take_off = cmd->land = cmd->declared = 0;
    cmd->vx = cmd->vy = cmd->yaw_rate = cmd->height = cmd->velocity = 0;
    cmd->decision_node = -1;
    status = tick_tree(s, &c);
    cmd->status = status;
    t = tip(s, 0);
    cmd->tip = t;
    cmd->action = t >= 0 ? bt_seek_nodes[t].action : -1;
    cmd->decision = cmd->decision_node >= 0 ? bt_seek_nodes[cmd->decision_node].decision : -1;
    return status;
}

int8_t bt_seek_tick(bt_seek_state *s, const bt_seek_inputs *in, bt_seek_command *cmd)
{
    bt_seek_sense(s, in);
    return bt_seek_decide(s, in, cmd);
}

void bt_seek_tick_many(void *states, uint32_t state_size, const bt_seek_inputs *in, bt_seek_command *cmd,
                       const uint8_t *what, int32_t n)
{
    /* the batch engine's tick: n runs' states side by side; what[i] 1 perceives run i, 2 perceives and decides */
    int32_t i;
    for (i = 0; i < n; i++) {
        bt_seek_state *s = (bt_seek_state *)(void *)((char *)states + (uint32_t)i * state_size);
        if (what[i] >= 1) {
            bt_seek_sense(s, &in[i]);
        }
        if (what[i] == 2) {
            (void)bt_seek_decide(s, &in[i], &cmd[i]);
        }
    }
}

void bt_seek_halt(bt_seek_state *s)
{
    invalidate(s, 0, BT_SEEK_NODES);
}

void bt_seek_init(bt_seek_state *s, uint64_t seed)
{
    bt_seek_init_drone(s, seed, 0);
}

void bt_seek_init_drone(bt_seek_state *s, uint64_t seed, int32_t drone)
{
    int16_t k;
    int32_t w;  /* the window holds up to 1,000,000 samples (MAX_C_WINDOW): an int16_t never reached its end */
    s->pc.signal = BT_NAN;
    s->pc.filtered = s->pc.filtered_min = s->pc.filtered_first = s->pc.signal_prev = (double)NAN;
    s->pc.sum = 0;
    s->pc.declared = 0;
    s->pc.count = 0;
    s->pc.head = 0;
    s->pc.readings = 0;
    for (w = 0; w < BT_SEEK_WINDOW; w++) {
        s->window_buf[w] = 0;
    }
    for (k = 0; k < BT_SEEK_NODES; k++) {
        s->status[k] = BT_INVALID;
        s->current[k] = -1;
        s->aux[k] = 0;
    }
    for (k = 0; k < BT_SEEK_TEAM_MAX; k++) {
        s->team.sent_ns[k] = -1;
        for (w = 0; w < BT_SEEK_SHARES_MAX; w++) {
            s->team.value[k][w] = BT_NAN;
        }
    }
    s->team.drone = drone;
    bt_seek_init_tree(s, seed, drone);
}

/* -- the team's packets (bt_seek.radio's format) ------------------------------------------------- */
int32_t bt_seek_share(const bt_seek_state *s, uint8_t *packet)
{
    double v[BT_SEEK_SHARES_MAX];
    int32_t i, n = 3;
    uint8_t count = 0;
    bt_seek_shared(s, v);
    packet[0] = BT_SEEK_P2P_VERSION;
    packet[1] = (uint8_t)(s->team.drone & 0xFF);
    for (i = 0; i < BT_SEEK_SHARES && i < BT_SEEK_SHARES_MAX; i++) {
        union { float f; uint32_t u; } x;
        if (bt_isnand_(v[i])) {
            continue;
        }
        x.f = (float)v[i];
        packet[n] = (uint8_t)i;
        packet[n + 1] = (uint8_t)(x.u & 0xFF);
        packet[n + 2] = (uint8_t)((x.u >> 8) & 0xFF);
        packet[n + 3] = (uint8_t)((x.u >> 16) & 0xFF);
        packet[n + 4] = (uint8_t)((x.u >> 24) & 0xFF);
        n += 5;
        count++;
    }
    packet[2] = count;
    return n;
}

int bt_seek_hear(bt_seek_state *s, int64_t sent_ns, const uint8_t *packet, int32_t len)
{
    bt_real v[BT_SEEK_SHARES_MAX];
    uint8_t seen[BT_SEEK_SHARES_MAX];
    int32_t i, count, sender;
    if (packet == 0 || len < 3 || len > BT_SEEK_P2P_MAX || packet[0] != BT_SEEK_P2P_VERSION) {
        return 0;
    }
    sender = packet[1];
    count = packet[2];
    if (len != 3 + 5 * count || sender >= BT_SEEK_TEAM_MAX || sender == s->team.drone || sent_ns < 0) {
        return 0;
    }
    for (i = 0; i < BT_SEEK_SHARES_MAX; i++) {
        v[i] = BT_NAN;
        seen[i] = 0;
    }
    for (i = 0; i < count; i++) {
        const uint8_t *p = packet + 3 + 5 * i;
        union { float f; uint32_t u; } x;
        x.u = (uint32_t)p[1] | ((uint32_t)p[2] << 8) | ((uint32_t)p[3] << 16) | ((uint32_t)p[4] << 24);
        int32_t at = (int32_t)p[0];
        if (at >= BT_SEEK_SHARES || at >= BT_SEEK_SHARES_MAX || seen[at] || (x.u & 0x7f800000u) == 0x7f800000u) {
            return 0;  /* an index out of range, a value twice, or not finite: the whole packet, as bt_seek.radio.decode */
        }
        seen[at] = 1;
        v[at] = (bt_real)x.f;
    }
    s->team.sent_ns[sender] = sent_ns;
    for (i = 0; i < BT_SEEK_SHARES_MAX; i++) {
        s->team.value[sender][i] = v[i];
    }
    return 1;
}

void bt_seek_shared_many(const void *states, uint32_t state_size, int32_t n, double *out)
{
    int32_t i;
    for (i = 0; i < n; i++) {
        bt_seek_shared((const bt_seek_state *)(const void *)((const char *)states + (uint32_t)i * state_size),
                       out + (uint32_t)i * BT_SEEK_SHARES_MAX);
    }
}

void bt_seek_team_many(void *states, uint32_t state_size, int32_t n, const int64_t *sent_ns, const double *values)
{
    int32_t i, k, j;
    for (i = 0; i < n; i++) {
        bt_seek_state *s = (bt_seek_state *)(void *)((char *)states + (uint32_t)i * state_size);
        for (k = 0; k < BT_SEEK_TEAM_MAX; k++) {
            s->team.sent_ns[k] = sent_ns[(uint32_t)i * BT_SEEK_TEAM_MAX + (uint32_t)k];
            for (j = 0; j < BT_SEEK_SHARES_MAX; j++) {
                s->team.value[k][j] = (bt_real)values[((uint32_t)i * BT_SEEK_TEAM_MAX + (uint32_t)k) * BT_SEEK_SHARES_MAX
                                                      + (uint32_t)j];
            }
        }
    }
}

int8_t bt_seek_node_status(const bt_seek_state *s, int16_t i)
{
    return i >= 0 && i < BT_SEEK_NODES ? s->status[i] : BT_INVALID;
}

uint32_t bt_seek_sizeof(int which)
{
    switch (which) {
    case 0: return (uint32_t)sizeof(bt_seek_inputs);
    case 1: return (uint32_t)sizeof(bt_seek_command);
    case 2: return (uint32_t)sizeof(bt_seek_state);
    case 3: return (uint32_t)sizeof(bt_real);
    default: return 0;
    }
}

/* -- commands ---------------------------------------------------------------------------------- */
static int moving_op(uint8_t op)
{
    return op == BT_OP_VELOCITY || op == BT_OP_STOP;
}

/* A full command list made shorter without changing what it does: in a run of velocities (and stops) the world
 * keeps only the last, so each run becomes its last. 1 when that freed room. */
static int compact_ops(bt_seek_command *cmd)
{
    uint8_t r, w = 0;
    for (r = 0; r < cmd->n_ops; r++) {
        if (w > 0 && moving_op(cmd->ops[r].op) && moving_op(cmd->ops[w - 1].op)) {
            cmd->ops[w - 1] = cmd->ops[r];
        } else {
            cmd->ops[w++] = cmd->ops[r];
        }
    }
    r = cmd->n_ops;
    cmd->n_ops = w;
    return w < r;
}

static void push_op(bt_seek_ctx *c, uint8_t op, bt_real a, bt_real b, bt_real d)
{
    bt_seek_command *cmd = c->cmd;
    bt_seek_op *slot;
    if (cmd->n_ops >= BT_SEEK_MAX_OPS) {
        /* full: a velocity (or stop) after another replaces it, as the world keeps only the last; else room is
         * made that way, and only a list that cannot be shortened overflows (said, docs/limits.md) */
        if (moving_op(op) && moving_op(cmd->ops[cmd->n_ops - 1].op)) {
            slot = &cmd->ops[cmd->n_ops - 1];
        } else if (compact_ops(cmd)) {
            slot = &cmd->ops[cmd->n_ops++];
        } else {
            cmd->overflow = 1;
            return;
        }
    } else {
        slot = &cmd->ops[cmd->n_ops++];
    }
    slot->op = op;
    slot->node = c->node;
    slot->a = a;
    slot->b = b;
    slot->c = d;
}

void bt_cmd_velocity(bt_seek_ctx *c, bt_real vx, bt_real vy, bt_real yaw_rate)
{
    push_op(c, BT_OP_VELOCITY, vx, vy, yaw_rate);
    c->cmd->has_velocity = 1;
    c->cmd->vx = vx;
    c->cmd->vy = vy;
    c->cmd->yaw_rate = yaw_rate;
}

void bt_cmd_stop(bt_seek_ctx *c)
{
    push_op(c, BT_OP_STOP, 0, 0, 0);
    c->cmd->has_velocity = 1;
    c->cmd->vx = c->cmd->vy = c->cmd->yaw_rate = 0;
}

void bt_cmd_take_off(bt_seek_ctx *c, bt_real height, bt_real velocity)
{
    push_op(c, BT_OP_TAKEOFF, height, velocity, 0);
    c->cmd->take_off = 1;
    c->cmd->height = height;
    c->cmd->velocity = velocity;
}

void bt_cmd_land(bt_seek_ctx *c, bt_real velocity)
{
    push_op(c, BT_OP_LAND, velocity, 0, 0);
    c->cmd->land = 1;
    c->cmd->velocity = velocity;
    c->cmd->has_velocity = 0;
    c->cmd->vx = c->cmd->vy = c->cmd->yaw_rate = 0;
}

void bt_declare(bt_seek_ctx *c)
{
    push_op(c, BT_OP_DECLARE, 0, 0, 0);
    c->pc->declared = 1;
    c->cmd->declared = 1;
}

/* -- helpers ------------------------------------------------------------------------------------ */
double bt_pymod(double x, double y)
{
    /* CPython's float_rem: fmod, then the divisor's sign; a zero remainder takes the divisor's sign too. The
     * remainders a wrap meets (|x| below 2y) are done without the library: x itself, x - y (exact by Sterbenz's
     * lemma for y <= x < 2y, as fmod is) or x + y (the sum CPython itself rounds) */
    double mod;
    if (y > 0) {
        if (x > 0 && x < y) {
            return x;
        }
        if (x >= y && x < 2 * y) {
            mod = x - y;
            return mod != 0 ? mod : 0.0;
        }
        if (x < 0 && x > -y) {
            return x + y;
        }
    }
    mod = (fmod)(x, y);
    if (mod != 0.0) {
        if ((y < 0) != (mod < 0)) {
            mod += y;
        }
    } else {
        mod = (copysign)(0.0, y);
    }
    return mod;
}

#ifndef BT_SEEK_DOUBLE
float bt_pymod_r(float x, float y)
{
    /* bt_pymod in float (the float build's derived C: within the float build's tolerance of the reference) */
    float mod;
    if (y > 0) {
        if (x > 0 && x < y) {
            return x;
        }
        if (x >= y && x < 2 * y) {
            mod = x - y;
            return mod != 0 ? mod : 0.0f;
        }
        if (x < 0 && x > -y) {
            return x + y;
        }
    }
    mod = (fmodf)(x, y);
    if (mod != 0.0f) {
        if ((y < 0) != (mod < 0)) {
            mod += y;
        }
    } else {
        mod = (copysignf)(0.0f, y);
    }
    return mod;
}
#endif

bt_real bt_wrap(bt_real a)
{
    /* Python's float %, the remainder taking the divisor's sign, in a step where that step is exact as
     * fmod is (Sterbenz: r - 2 pi is exact for r in [pi, 4 pi]), else fmod: the same number, without
     * a library call for the angles a turn meets (yaw + up to one turn) */
    const bt_real two_pi = (bt_real)(2.0 * BT_PI);
    bt_real r = a + (bt_real)BT_PI;
    if (r >= 0 && r < two_pi) {
        /* already there */
    } else if (r >= two_pi && r < 2 * two_pi) {
        r -= two_pi;
    } else if (r < 0 && r > -two_pi) {
        r += two_pi;  /* fmod gives r itself; Python then adds the divisor */
    } else {
        r = (bt_real)fmod(r, two_pi);
        if (r != 0 && r < 0) {
            r += two_pi;
        }
    }
    return r - (bt_real)BT_PI;
}

/* seconds within what int64 ns holds (a parameter set to NaN or 1e30 must not make an undefined conversion) */
static double ns_range(double seconds)
{
    if (!(seconds > -1.0)) {
        return -1.0;
    }
    return seconds < 9.0e9 ? seconds : 9.0e9;
}

int64_t bt_ns_ends(double seconds)
{
    return (int64_t)ceil(ns_range(seconds) * 1e9 - 1.0);
}

int64_t bt_ns_strict(double seconds)
{
    return (int64_t)ceil(ns_range(seconds) * 1e9);
}

int bt_nearest_beam(const bt_real ranges[BT_SEEK_BEAMS], bt_real *dist)
{
    /* deprecated (bt_seek.h): no built-in form calls it */
    int k, best = -1;
    bt_real d = (bt_real)INFINITY;
    for (k = 0; k < BT_SEEK_HORIZONTAL_BEAMS; k++) {
        if (!bt_isnan(ranges[k]) && ranges[k] < d) {
            best = k;
            d = ranges[k];
        }
    }
    *dist = d;
    return best;
}

/* -- random streams: numpy's SeedSequence and PCG64 ---------------------------------------------- */
#define SS_INIT_A 0x43b0d7e5u
#define SS_MULT_A 0x931e8875u
#define SS_INIT_B 0x8b51f9ddu
#define SS_MULT_B 0x58f38dedu
#define SS_MIX_L 0xca01f9ddu
#define SS_MIX_R 0x4973f715u
#define SS_POOL 4
#define SS_MAX_KEY 10

static uint32_t hashmix(uint32_t value, uint32_t *hash_const)
{
    value ^= *hash_const;
    *hash_const *= SS_MULT_A;
    value *= *hash_const;
    value ^= value >> 16;
    return value;
}

static uint32_t mix(uint32_t x, uint32_t y)
{
    uint32_t r = SS_MIX_L * x - SS_MIX_R * y;
    return r ^ (r >> 16);
}

/* (hi, lo) * (bhi, blo) mod 2^128 */
static void mul128(uint64_t *hi, uint64_t *lo, uint64_t bhi, uint64_t blo)
{
    uint64_t a0 = *lo & 0xffffffffu, a1 = *lo >> 32, b0 = blo & 0xffffffffu, b1 = blo >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & 0xffffffffu) + (p10 & 0xffffffffu);
    uint64_t low = (mid << 32) | (p00 & 0xffffffffu);
    uint64_t high = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
    high += *hi * blo + *lo * bhi;
    *hi = high;
    *lo = low;
}

static void add128(uint64_t *hi, uint64_t *lo, uint64_t bhi, uint64_t blo)
{
    uint64_t low = *lo + blo;
    *hi += bhi + (low < blo);
    *lo = low;
}

#define PCG_MULT_HI 2549297995355413924ull
#define PCG_MULT_LO 4865540595714422341ull

static void pcg_step(bt_seek_rng *r)
{
    mul128(&r->state_hi, &r->state_lo, PCG_MULT_HI, PCG_MULT_LO);
    add128(&r->state_hi, &r->state_lo, r->inc_hi, r->inc_lo);
}

static uint64_t pcg_next(bt_seek_rng *r)
{
    uint64_t x;
    unsigned rot;
    pcg_step(r);
    x = r->state_hi ^ r->state_lo;
    rot = (unsigned)(r->state_hi >> 58);
    return (x >> rot) | (x << ((64u - rot) & 63u));
}

double bt_rng_random(bt_seek_rng *r)
{
    return (double)(pcg_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

void bt_rng_seed(bt_seek_rng *r, uint64_t seed, const uint32_t *key, int n_key)
{
    uint32_t entropy[SS_POOL + SS_MAX_KEY];
    uint32_t pool[SS_POOL], words[8];
    uint32_t hash_const = SS_INIT_A;
    uint64_t val[4];
    int n = 0, i, j;
    entropy[n++] = (uint32_t)seed;
    if (seed >> 32) {
        entropy[n++] = (uint32_t)(seed >> 32);
    }
    if (n_key > SS_MAX_KEY) {
        n_key = SS_MAX_KEY;
    }
    if (n_key > 0) {
        while (n < SS_POOL) {
            entropy[n++] = 0;
        }
    }
    for (i = 0; i < n_key; i++) {
        entropy[n++] = key[i];
    }
    for (i = 0; i < SS_POOL; i++) {
        pool[i] = hashmix(i < n ? entropy[i] : 0u, &hash_const);
    }
    for (i = 0; i < SS_POOL; i++) {
        for (j = 0; j < SS_POOL; j++) {
            if (i != j) {
                pool[j] = mix(pool[j], hashmix(pool[i], &hash_const));
            }
        }
    }
    for (i = SS_POOL; i < n; i++) {
        for (j = 0; j < SS_POOL; j++) {
            pool[j] = mix(pool[j], hashmix(entropy[i], &hash_const));
        }
    }
    hash_const = SS_INIT_B;
    for (i = 0; i < 8; i++) {
        uint32_t v = pool[i % SS_POOL] ^ hash_const;
        hash_const *= SS_MULT_B;
        v *= hash_const;
        words[i] = v ^ (v >> 16);
    }
    for (i = 0; i < 4; i++) {
        val[i] = (uint64_t)words[2 * i] | ((uint64_t)words[2 * i + 1] << 32);
    }
    /* numpy's pcg64_set_seed: state from val[0] (high), val[1]; increment from val[2], val[3] */
    r->state_hi = 0;
    r->state_lo = 0;
    r->inc_hi = (val[2] << 1) | (val[3] >> 63);
    r->inc_lo = (val[3] << 1) | 1u;
    pcg_step(r);
    add128(&r->state_hi, &r->state_lo, val[0], val[1]);
    pcg_step(r);
}

/* A swarm's drone k > 0 draws from streams of its own, keyed ("behaviour", "drone", "k", ...), as
   RunContext.rng keys them: the CRC-32s of "drone" and of "0" .. "15" (16 drones at most, scenario.drones). */
static const uint32_t BT_CRC_DRONE = 0xee8b1164u;
static const uint32_t BT_CRC_NUMBER[16] = {0xf4dbdf21u, 0x83dcefb7u, 0x1ad5be0du, 0x6dd28e9bu, 0xf3b61b38u, 0x84b12baeu, 0x1db87a14u, 0x6abf4a82u, 0xfa005713u, 0x8d076785u, 0xa15d25e1u, 0xd65a1577u, 0x4f5344cdu, 0x3854745bu, 0xa630e1f8u, 0xd137d16eu};

void bt_seek_seed_stream(bt_seek_rng *r, uint64_t seed, const uint32_t *key, int n_key, int32_t drone)
{
    uint32_t keyed[SS_MAX_KEY];
    int i, n = 0;
    if (drone <= 0 || drone >= 16 || n_key < 1) {
        bt_rng_seed(r, seed, key, n_key);
        return;
    }
    keyed[n++] = key[0];
    keyed[n++] = BT_CRC_DRONE;
    keyed[n++] = BT_CRC_NUMBER[drone];
    for (i = 1; i < n_key && n < SS_MAX_KEY; i++) {
        keyed[n++] = key[i];
    }
    bt_rng_seed(r, seed, keyed, n);
}

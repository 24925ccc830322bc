/*
 * bt-seek on board: the flight around the tree, as the Python crazyflie world flies it, in portable C.
 *
 * The Crazyflie app (bt_seek_app.c, the firmware glue) and the simulated drone of `bt-seek cfsim
 * --onboard` both call this, so the two fly the same code. Each tick, the caller fills a
 * bt_seek_board with what the drone's log variables say, calls bt_seek_flight_step, and sends the
 * bt_seek_setpoint it gets (a hover setpoint: body velocity, yaw rate, absolute height).
 *
 * The rules, those of bt_seek's crazyflie world and runner:
 * - the run starts when `run` goes to 1 (the parameter btseek.run): the tree is initialised with the
 *   seed and ticked every period; TakeOff ramps the height setpoint up at its velocity, Land and a
 *   declaration ramp it down; the drone counts as flying once the ramp is over and the estimate is at
 *   85 % of the height (or 2 s later), and as landed once the ramp is down and the estimate is under
 *   5 cm (or 2 s later), when the motors are stopped;
 * - the root's SUCCESS or FAILURE ends the mission: stop, then land;
 * - fail-safes land the drone and end the run: `run` back to 0, a sensor reading that is not a number
 *   or no reading arriving for `sensor_timeout_ms` (a deck that went silent: judged by arrival, as the
 *   crazyflie world judges its log packets, never by the value, which may honestly stay the same), a
 *   battery voltage whose 1 s mean is under `min_vbat`, and `max_time_ms`;
 * - a swarm (each drone with this app, `drone` its number): once this drone has declared the source, it tells the
 *   others over the peer-to-peer radio (bt_seek_flight_tell, BT_TELL_TIMES packets a tick apart: the radio gives
 *   no guarantee), and a teammate's declaration (bt_seek_flight_hear) ends this drone's run: it lands
 *   (BT_END_TEAM_DECLARED). The packet is bt_seek.radio's: version 1, the sender, a count of 1, the index
 *   BT_P2P_DECLARED and the declaration's time since the run began (s, a little-endian float32);
 * - a tree whose behaviours share values (BT_SEEK_SHARES > 0): every tick that tells no declaration, the running
 *   drone broadcasts its shares (bt_seek_share), and a teammate's share packet is its team perception
 *   (bt_seek_hear), stamped with the time it arrived (the drones' clocks are not one clock: an age is from arrival).
 */
#ifndef BT_SEEK_FLIGHT_H
#define BT_SEEK_FLIGHT_H

#include "bt_seek.h"

/* What the drone reports at a tick (its log variables). */
typedef struct {
    uint8_t run;                    /* btseek.run */
    float reading;                  /* the source sensor's log variable, in the sensor's units */
    uint8_t reading_new;            /* a new reading arrived since the previous tick (the glue says when) */
    float x, y, z, yaw_deg;         /* stateEstimate.x, .y, .z (m), .yaw (deg) */
    uint16_t range_mm[BT_SEEK_BEAMS];  /* range.front, back, left, right, up (mm; 8000 and up: nothing) */
    float vbat;                     /* pm.vbat (V) */
} bt_seek_board;

/* What to send this tick. */
typedef struct {
    uint8_t send;                   /* send a hover setpoint */
    uint8_t motors_off;             /* send a stop setpoint (and hand the commander back) */
    float vx, vy, yaw_rate_deg, z;  /* body m/s, deg/s (counter-clockwise), m */
} bt_seek_setpoint;

/* The flight's phases (btseek.phase). */
#define BT_PHASE_IDLE 0             /* waiting for btseek.run = 1 */
#define BT_PHASE_RUNNING 1          /* the tree is ticking */
#define BT_PHASE_LANDING 2          /* the run has ended; coming down */
#define BT_PHASE_DONE 3             /* landed; waiting for btseek.run = 0 */

/* Why the run ended (btseek.end). */
#define BT_END_NONE 0
#define BT_END_DECLARED 1
#define BT_END_TREE_SUCCESS 2
#define BT_END_TREE_FAILURE 3
#define BT_END_STOPPED 4            /* btseek.run = 0 */
#define BT_END_SENSOR 5             /* silent or not a number */
#define BT_END_BATTERY 6
#define BT_END_TIMEOUT 7
#define BT_END_LANDED 8             /* came down by itself */
#define BT_END_TEAM_DECLARED 9      /* a teammate declared the source (its peer-to-peer packet): landed */

/* The team's packets (bt_seek.radio's format). */
#define BT_P2P_VERSION 1
#define BT_P2P_DECLARED 255         /* the value's index that says "declared" */
#define BT_P2P_DECLARATION_BYTES 8  /* version, sender, count, index, float32 */
#define BT_TELL_TIMES 10            /* a declaration is told this many times, a tick apart */

#define BT_STATE_LANDED 0
#define BT_STATE_CLIMBING 1
#define BT_STATE_FLYING 2
#define BT_STATE_LANDING 3

#define BT_VBAT_SAMPLES 64

typedef struct {
    /* settings (the app's parameters) */
    uint32_t period_ms, sensor_timeout_ms, max_time_ms;
    float min_vbat, land_velocity;
    /* the run */
    uint8_t phase, end, state, has_flown;
    int8_t status;                  /* the root's last status */
    int16_t action, decision;       /* the last tick's action, and the last decision (codes) */
    uint32_t t0_ms, ticks, decisions;
    /* the height ramp */
    float z_from, z_to, z_rate;
    uint32_t z_t0_ms, ramp_done_ms;
    uint8_t ramp_done;
    float vx, vy, yaw_rate;         /* the velocity setpoint, rad/s */
    /* fail-safes */
    uint32_t last_arrival_ms;       /* when the last reading arrived */
    float vbat[BT_VBAT_SAMPLES];
    uint32_t vbat_ms[BT_VBAT_SAMPLES];
    uint32_t vbat_n, vbat_head;
    /* the tree */
    bt_seek_state tree;
    bt_seek_inputs in;
    bt_seek_command cmd;
    /* the team */
    uint8_t drone;                  /* this drone's number (btseek.drone): the sender of its packets */
    uint8_t heard;                  /* a teammate's declaration arrived, not yet acted on */
    uint8_t told;                   /* declaration packets sent this run */
    uint32_t declared_ms;           /* when this drone declared, since the run began */
    uint32_t heard_packets, bad_packets;  /* since the run started */
    uint32_t shared_heard, shared_told;   /* share packets heard (kept) and told, since the run started */
    uint32_t now_ms;                /* the last step's time since the run began: when a packet heard arrived */
} bt_seek_flight;

/* Settings to their defaults (the crazyflie world's: 3 s sensor timeout, 3.1 V, 0.3 m/s fail-safe landing). */
void bt_seek_flight_defaults(bt_seek_flight *f, uint32_t period_ms, uint32_t max_time_ms);
/* A new run: the tree initialised with `seed` (set its parameters after this, before the first step). */
void bt_seek_flight_start(bt_seek_flight *f, uint64_t seed, uint32_t now_ms);
/* One tick; returns the phase. */
uint8_t bt_seek_flight_step(bt_seek_flight *f, uint32_t now_ms, const bt_seek_board *board, bt_seek_setpoint *sp);
/* For hosts that load this as a library: sizeof(bt_seek_flight), and a field by number (0 phase, 1 end,
 * 2 state, 3 the root's status, 4 ticks, 5 decisions, 6 the last decision's code, 7 the last action's, 8 the
 * declaration packets heard, 9 the packets ignored, 10 the declaration packets told, 11 the share packets heard and
 * kept, 12 the share packets told). */
uint32_t bt_seek_flight_sizeof(void);
/* A peer-to-peer packet a teammate broadcast (`len` bytes): its declaration ends this drone's running run at the
 * next step (it lands: BT_END_TEAM_DECLARED); its shares (a packet of this tree's shares) are the tree's team from
 * the next tick; this drone's own, a packet of another kind or a malformed one is counted and ignored. Returns 1 for
 * a teammate's declaration, 2 for its shares kept. */
int bt_seek_flight_hear(bt_seek_flight *f, const uint8_t *data, uint32_t len);
/* The packet to broadcast after this step into `buf` (`cap` bytes): its length, or 0 for none. A declaration is told
 * first (BT_TELL_TIMES steps); else, while the tree runs and shares something, its shares. */
uint32_t bt_seek_flight_tell(bt_seek_flight *f, uint8_t *buf, uint32_t cap);
bt_seek_state *bt_seek_flight_tree(bt_seek_flight *f);
void bt_seek_flight_set_sensor_timeout_ms(bt_seek_flight *f, double v);
void bt_seek_flight_set_min_vbat(bt_seek_flight *f, double v);
void bt_seek_flight_set_land_velocity(bt_seek_flight *f, double v);
void bt_seek_flight_set_max_time_ms(bt_seek_flight *f, double v);
void bt_seek_flight_set_drone(bt_seek_flight *f, double v);  /* 0-254, else kept */
int32_t bt_seek_flight_get(const bt_seek_flight *f, int what);

#endif /* BT_SEEK_FLIGHT_H */

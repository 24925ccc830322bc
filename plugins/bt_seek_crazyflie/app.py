"""A tree as a Crazyflie app-layer folder (``bt-seek export TREE --format crazyflie-app -o DIR``).

An export format of this plugin (entry point ``bt_seek.exports``: ``crazyflie-app``): the core gives the tree's C
and the portable flight around it (:class:`bt_seek.CExport`); this module writes the Crazyflie firmware's part.
The folder is laid out as the firmware's ``examples/app_*`` are: a ``Makefile`` that includes the
firmware's ``tools/make/oot.mk`` from ``CRAZYFLIE_BASE``, a ``Kbuild``, an ``app-config`` that enables
the app layer with the stack the tree needs, and ``src/`` with the tree's C (:mod:`.generate`), the
flight around it (``bt_seek_flight.c``, portable, the same file ``cfsim --onboard`` flies) and the
firmware glue (``bt_seek_app.c``): ``appMain``, the ``btseek`` parameter group (``run``, ``seed``, the
fail-safes' settings and the tree's parameters) and the ``btseek`` log group (decision, action,
status, signal, phase, why the run ended).
"""

from __future__ import annotations

from typing import Any

from bt_seek import BtSeekError, CExport

#: The app's stack in 32-bit words (APP_STACKSIZE): the firmware's default, 300 words, with room to spare
#: over the worst stack the tree's tick needs (bench/onboard.py measures it; docs/onboard.md gives it).
APP_STACK_WORDS = 300
#: A parameter's name and its group (``btseek``) must fit the firmware's TOC packet: 26 bytes with two NULs.
MAX_PARAM_NAME = 26 - 2 - len("btseek")
_LOG_READ = {"float": "logGetFloat", "int8_t": "logGetInt", "int16_t": "logGetInt", "int32_t": "logGetInt",
             "uint8_t": "logGetUint", "uint16_t": "logGetUint", "uint32_t": "logGetUint"}
_FIXED = ("run", "seed", "drone", "max_time", "sensor_timeout", "min_vbat", "land_velocity")


def crazyflie_app(export: CExport) -> dict[str, str]:
    """The app folder's files (relative path -> text), from the tree's C (``export``).

    The app reads the sensor's :class:`~bt_seek.LogBinding` (its ``crazyflie`` binding), takes the tree's settable
    parameters (``export.defaults``) in their ranges (``export.ranges``: a value set out of range, or NaN, is
    replaced by the default at the run's start) and the app's own settings (``export.app_settings``).
    """
    tf = export.tree
    try:
        binding = export.sensor.binding("crazyflie")
    except BtSeekError as exc:
        raise BtSeekError(f"{tf.path}: sensor '{tf.sensor.name}' has no binding on a Crazyflie: {exc}") from None
    sources, defaults = export.sources, export.defaults
    group, _, name = binding.variable.partition(".")
    if not group or not name or binding.ctype not in _LOG_READ:
        raise BtSeekError(f"sensor '{tf.sensor.name}': its log variable {binding.variable!r} ({binding.ctype}) is "
                          f"not one the app can read (a group.name of type {', '.join(_LOG_READ)})")
    for key in defaults:
        if len(key) > MAX_PARAM_NAME or key in _FIXED:
            raise BtSeekError(f"{tf.path}: parameter '{key}' cannot be a firmware parameter of group btseek "
                              f"(at most {MAX_PARAM_NAME} characters, and not one of {', '.join(_FIXED)})")
    tick_hz = float(tf.run["tick_hz"])
    period_ms = round(1000.0 / tick_hz)
    if abs(1000.0 / period_ms - tick_hz) > 1e-9:
        raise BtSeekError(f"{tf.path}: run.tick_hz {tick_hz:g} is not a whole number of milliseconds per tick, "
                          "which the firmware's scheduler needs")
    sensor_ms = export.sensor_period_ms()
    files = {f"src/{k}": v for k, v in sources.items() if not k.endswith(".json")}
    files["src/bt_seek_flight.h"] = export.runtime("bt_seek_flight.h")
    files["src/bt_seek_flight.c"] = export.runtime("bt_seek_flight.c")
    files["src/bt_seek_app.c"] = _glue(export, group, name, binding, period_ms, sensor_ms)
    files["src/Kbuild"] = ("# the tree's C builds without a warning: these flags hold for this folder only (the firmware's own\n"
                           "# sources are built with the firmware's flags)\nccflags-y += -Wall -Wextra -Werror\n"
                           "obj-y += bt_seek_app.o\nobj-y += bt_seek_flight.o\nobj-y += bt_seek_runtime.o\nobj-y += bt_seek_tree.o\n")
    files["Kbuild"] = "obj-y += src/\n"
    files["app-config"] = (f"CONFIG_APP_ENABLE=y\nCONFIG_APP_PRIORITY=1\nCONFIG_APP_STACKSIZE={APP_STACK_WORDS}\n")
    files["Makefile"] = _MAKEFILE
    files["README.md"] = _readme(tf, binding, period_ms, defaults)
    files["bt_seek_tree.json"] = sources["bt_seek_tree.json"]
    return files


_MAKEFILE = """# A bt-seek tree as a Crazyflie app (bt-seek export --format crazyflie-app). Build it against a checkout
# of the firmware, with its submodules and the arm-none-eabi toolchain:
#
#   make CRAZYFLIE_BASE=/path/to/crazyflie-firmware
#   cfloader flash build/cf2.bin stm32-fw -w radio://0/80/2M/E7E7E7E7E7
#
CRAZYFLIE_BASE ?= ../crazyflie-firmware
OOT_CONFIG := $(PWD)/app-config

include $(CRAZYFLIE_BASE)/tools/make/oot.mk
"""


def _readme(tf: Any, binding: Any, period_ms: int, defaults: dict[str, float]) -> str:
    params = "\n".join(f"| `btseek.{k}` | float | {v:g} |" for k, v in sorted(defaults.items()))
    return f"""# {tf.name} as a Crazyflie app

Exported by `bt-seek export {tf.path} --format crazyflie-app`. Do not edit `src/bt_seek_tree.*`: export
the tree file again.

Build and flash (docs/onboard.md has the whole procedure):

    make CRAZYFLIE_BASE=/path/to/crazyflie-firmware
    cfloader flash build/cf2.bin stm32-fw -w radio://0/80/2M/E7E7E7E7E7

The app ticks the tree every {period_ms} ms once the parameter `btseek.run` is set to 1, reading the
Multi-ranger, the state estimate and `{binding.variable}` through the log API, and sending hover setpoints
itself: nothing crosses the radio while it flies. It lands on `btseek.run` = 0, on a sensor that goes
silent (`btseek.sensor_timeout`), on a low battery (`btseek.min_vbat`) and at `btseek.max_time`.

| parameter | type | default |
|---|---|---|
| `btseek.run` | uint8 | 0 |
| `btseek.seed` | uint32 | 0 |
| `btseek.max_time` | float | {tf.run["max_time"]:g} s |
| `btseek.sensor_timeout` | float | 3 s |
| `btseek.min_vbat` | float | 3.1 V |
| `btseek.land_velocity` | float | {tf.run["land_velocity"]:g} m/s |
{params}

Log group `btseek`: `decision`, `action` (codes: `bt_seek_tree.json`), `status`, `signal`, `filtered`,
`phase` (0 idle, 1 running, 2 landing, 3 done), `end` (why the run ended: bt_seek_flight.h), `ticks`,
`decisions` (how many so far: a new one each time it grows).
"""


def _f(x: float) -> str:
    return f"{float(x)!r}f"


def _glue(export: CExport, group: str, name: str, binding: Any, period_ms: int, sensor_ms: int) -> str:
    tf, defaults, ranges = export.tree, export.defaults, export.ranges
    c_string, c_comment = export.c_string, export.c_comment
    read = _LOG_READ[binding.ctype]
    cast = "" if read == "logGetFloat" else "(float)"
    pvars = "\n".join(f"static float p_{k} = {_f(v)};" for k, v in sorted(defaults.items()))
    psets = "\n".join(
        f"    bt_seek_set_param(&flight.tree, {c_string(k)}, "
        f"(double)in_range(p_{k}, {_f(ranges.get(k, (-3e38, 3e38))[0])}, {_f(ranges.get(k, (-3e38, 3e38))[1])}, {_f(v)}));"
        for k, v in sorted(defaults.items()))
    app_defaults = {"max_time": float(tf.run["max_time"]), "sensor_timeout": 3.0, "min_vbat": 3.1,
                    "land_velocity": float(tf.run["land_velocity"])}
    fixed = {k: f"in_range({k}_param, {_f(lo)}, {_f(hi)}, {_f(app_defaults[k])})" for k, (lo, hi) in export.app_settings.items()}
    padds = "\n".join(f"PARAM_ADD(PARAM_FLOAT, {k}, &p_{k})" for k in sorted(defaults))
    return f"""/*
 * {c_comment(tf.name)} as a Crazyflie app: the firmware glue around bt_seek_flight.c. Generated by bt-seek
 * (export --format crazyflie-app): do not edit; export the tree file again.
 */
#include <string.h>
#include <stdint.h>
#include <stdbool.h>

#include "app.h"
#include "FreeRTOS.h"
#include "task.h"
#include "queue.h"
#include "commander.h"
#include "radiolink.h"
#include "log.h"
#include "param.h"

#define DEBUG_MODULE "BTSEEK"
#include "debug.h"

#include "bt_seek_flight.h"

#define BT_SEEK_PERIOD_MS {period_ms}         /* run.tick_hz {float(tf.run["tick_hz"]):g} */
#define BT_SEEK_SENSOR_PERIOD_MS {sensor_ms}  /* a new reading of {c_comment(binding.variable)} this often */
/* above the radio's setpoints (COMMANDER_PRIORITY_CRTP): the app flies, the link only watches */
#define BT_SEEK_PRIORITY COMMANDER_PRIORITY_EXTRX
/* teammates' peer-to-peer packets waiting for the next tick (the radio's own P2P queue holds 5) */
#define BT_SEEK_P2P_QUEUE 8

/* names reach the firmware only as string data, printed with %s */
static const char tree_name[] = {c_string(tf.name)};
static const char sensor_group[] = {c_string(group)};
static const char sensor_name[] = {c_string(name)};

static bt_seek_flight flight;
static bt_seek_board board;
static bt_seek_setpoint out;
static setpoint_t setpoint;

static uint8_t run_param;
static uint32_t seed_param;
static uint8_t drone_param;  /* this drone's number in a swarm: the sender of its peer-to-peer packets */
static QueueHandle_t p2p_in;
static P2PPacket heard, told;
static float max_time_param = {float(tf.run["max_time"])!r}f;
static float sensor_timeout_param = 3.0f;
static float min_vbat_param = 3.1f;
static float land_velocity_param = {float(tf.run["land_velocity"])!r}f;
{pvars}

static int16_t log_decision = -1, log_action = -1;
static int8_t log_status;
static uint8_t log_phase, log_end;
static uint32_t log_ticks, log_decisions;
static float log_signal, log_filtered;

/* a parameter as the app takes it: in its range, else (NaN included) the tree file's value */
static float in_range(float v, float lo, float hi, float dflt)
{{
    return (v >= lo && v <= hi) ? v : dflt;
}}

/* a teammate's peer-to-peer packet, in the radio link's task: queued for the app's next tick, never waited on */
static void on_p2p(P2PPacket *p)
{{
    if (p2p_in != 0 && p->size <= P2P_MAX_DATA_SIZE) {{
        (void)xQueueSend(p2p_in, p, 0);
    }}
}}

static void start(uint32_t now)
{{
    flight.sensor_timeout_ms = (uint32_t)({fixed["sensor_timeout"]} * 1000.0f);
    flight.min_vbat = {fixed["min_vbat"]};
    flight.land_velocity = {fixed["land_velocity"]};
    flight.max_time_ms = (uint32_t)({fixed["max_time"]} * 1000.0f);
    bt_seek_flight_start(&flight, seed_param, now);
    flight.drone = drone_param;
{psets}
    DEBUG_PRINT("run: seed %lu\\n", (unsigned long)seed_param);
}}

void appMain(void)
{{
    static const char *const beams[BT_SEEK_BEAMS] = {{"front", "back", "left", "right", "up"}};
    logVarId_t id_x = logGetVarId("stateEstimate", "x"), id_y = logGetVarId("stateEstimate", "y");
    logVarId_t id_z = logGetVarId("stateEstimate", "z"), id_yaw = logGetVarId("stateEstimate", "yaw");
    logVarId_t id_vbat = logGetVarId("pm", "vbat");
    logVarId_t id_sensor = logGetVarId(sensor_group, sensor_name);
    logVarId_t id_range[BT_SEEK_BEAMS];
    TickType_t wake;
    uint32_t last_reading = 0;
    int k;
    for (k = 0; k < BT_SEEK_BEAMS; k++) {{
        id_range[k] = logGetVarId("range", beams[k]);
    }}
    bt_seek_flight_defaults(&flight, BT_SEEK_PERIOD_MS, (uint32_t)(max_time_param * 1000.0f));
    p2p_in = xQueueCreate(BT_SEEK_P2P_QUEUE, sizeof(P2PPacket));
    p2pRegisterCB(on_p2p);
    if (!logVarIdIsValid(id_sensor)) {{
        DEBUG_PRINT("no log variable %s.%s: is the sensor deck attached?\\n", sensor_group, sensor_name);
    }}
    DEBUG_PRINT("tree %s ready: set btseek.run = 1 to start\\n", tree_name);
    wake = xTaskGetTickCount();
    while (1) {{
        uint32_t now;
        vTaskDelayUntil(&wake, M2T(BT_SEEK_PERIOD_MS));
        now = T2M(xTaskGetTickCount());
        if (flight.phase == BT_PHASE_IDLE && run_param) {{
            start(now);
            last_reading = now - BT_SEEK_SENSOR_PERIOD_MS;
        }}
        board.run = run_param;
        board.reading = logVarIdIsValid(id_sensor) ? {cast}{read}(id_sensor) * {float(binding.scale)!r}f : (float)NAN;
        /* a reading arrives once a sensor period while the deck's variable exists: silence is judged by arrival,
         * never by the value, which may honestly stay the same (a dark room, no gas) */
        board.reading_new = logVarIdIsValid(id_sensor) && now - last_reading >= BT_SEEK_SENSOR_PERIOD_MS;
        if (board.reading_new) {{
            last_reading = now;
        }}
        board.x = logGetFloat(id_x);
        board.y = logGetFloat(id_y);
        board.z = logGetFloat(id_z);
        board.yaw_deg = logGetFloat(id_yaw);
        for (k = 0; k < BT_SEEK_BEAMS; k++) {{
            board.range_mm[k] = logVarIdIsValid(id_range[k]) ? (uint16_t)logGetUint(id_range[k]) : 8000;
        }}
        board.vbat = logGetFloat(id_vbat);
        while (p2p_in != 0 && xQueueReceive(p2p_in, &heard, 0) == pdTRUE) {{
            (void)bt_seek_flight_hear(&flight, heard.data, heard.size);
        }}
        bt_seek_flight_step(&flight, now, &board, &out);
        told.size = (uint8_t)bt_seek_flight_tell(&flight, told.data, P2P_MAX_DATA_SIZE);
        if (told.size) {{  /* its declaration, else its tree's shares: a broadcast, no acknowledgement */
            told.port = 0;
            (void)radiolinkSendP2PPacketBroadcast(&told);
        }}
        if (out.send) {{
            memset(&setpoint, 0, sizeof(setpoint));
            setpoint.mode.z = modeAbs;
            setpoint.position.z = out.z;
            setpoint.mode.yaw = modeVelocity;
            setpoint.attitudeRate.yaw = out.yaw_rate_deg;
            setpoint.mode.x = modeVelocity;
            setpoint.mode.y = modeVelocity;
            setpoint.velocity.x = out.vx;
            setpoint.velocity.y = out.vy;
            setpoint.velocity_body = true;
            commanderSetSetpoint(&setpoint, BT_SEEK_PRIORITY);
        }}
        if (out.motors_off) {{
            memset(&setpoint, 0, sizeof(setpoint));
            commanderSetSetpoint(&setpoint, BT_SEEK_PRIORITY);
            commanderRelaxPriority();
            DEBUG_PRINT("landed (end %d)\\n", (int)flight.end);
        }}
        log_decision = flight.decision;
        log_action = flight.action;
        log_status = flight.status;
        log_phase = flight.phase;
        log_end = flight.end;
        log_ticks = flight.ticks;
        log_decisions = flight.decisions;
        log_signal = (float)flight.tree.pc.signal;
        log_filtered = (float)flight.tree.pc.filtered;
    }}
}}

PARAM_GROUP_START(btseek)
PARAM_ADD(PARAM_UINT8, run, &run_param)
PARAM_ADD(PARAM_UINT32, seed, &seed_param)
PARAM_ADD(PARAM_UINT8, drone, &drone_param)
PARAM_ADD(PARAM_FLOAT, max_time, &max_time_param)
PARAM_ADD(PARAM_FLOAT, sensor_timeout, &sensor_timeout_param)
PARAM_ADD(PARAM_FLOAT, min_vbat, &min_vbat_param)
PARAM_ADD(PARAM_FLOAT, land_velocity, &land_velocity_param)
{padds}
PARAM_GROUP_STOP(btseek)

LOG_GROUP_START(btseek)
LOG_ADD(LOG_INT16, decision, &log_decision)
LOG_ADD(LOG_INT16, action, &log_action)
LOG_ADD(LOG_INT8, status, &log_status)
LOG_ADD(LOG_UINT8, phase, &log_phase)
LOG_ADD(LOG_UINT8, end, &log_end)
LOG_ADD(LOG_UINT32, ticks, &log_ticks)
LOG_ADD(LOG_UINT32, decisions, &log_decisions)
LOG_ADD(LOG_FLOAT, signal, &log_signal)
LOG_ADD(LOG_FLOAT, filtered, &log_filtered)
LOG_GROUP_STOP(btseek)
"""

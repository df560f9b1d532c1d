"""Benchmark: the simulator's speed for 20 and 1000 vehicles at dt = 10 ms, against named baselines.

Measured in one run on one machine (each figure is the best of several repeats; the median is shown too):

a) ``mvp.sim.Simulator.step(0.01)`` alone: steps per second and real-time factor, side by side
   with the *python loop* baseline defined in this file (:class:`PythonLoopSim`: the same motor
   model and exact-arc kinematics, one vehicle at a time with the ``math`` module, walls but no
   vehicle-vehicle contacts, so it does less work than the simulator and the ratio is a lower bound);
b) the lab-style loop the performance goals are defined on::

       for t in fleet.run(hz=100, seconds=S):
           poses = fleet.poses()
           fleet.drive({vid: (left, right) for vid, (left, right) in zip(ids, commands(t).tolist())})

   and the same loop with ``fleet.drive(array)``, which shows what building the dict costs;
c) IR-SIM (``pip install ir-sim``, in the project's ``bench`` extra) with 20 differential-drive
   robots on the same start grid and arcs, headless, stepping as fast as it can, in three
   collision modes; the goal compares with the fastest mode in which every robot keeps driving.

Goals (issue 2): lab loop >= 300x real time with 20 vehicles, >= 40x with 1000 vehicles,
>= 10x the python loop with 1000 vehicles, and >= 10x IR-SIM's steps per second with 20.
With 1000 vehicles both forms of drive() are judged: the (N, 2) array a swarm program uses,
and the per-vehicle dict, whose building alone (in the loop, before drive() sees it) takes
more than half the 250 us a tick may cost at 40x; the report says how the tick splits.
Goals are reported (PASS / BELOW GOAL), not asserted: the script exits 0 unless it crashes.

Run: ``python benchmarks/bench_sim.py`` (about half a minute; ``--quick`` for a smoke run of a few seconds).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import platform
import random
import statistics
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

import mvp
from mvp.arena import Arena
from mvp.geometry import Pose
from mvp.sim import MotorFaults, Simulator
from mvp.vehicle import MICRO_MVP, VehicleSpec, thrusts_to_twist

DT_S = 0.01
"""Physics step and control period of every measurement, seconds (the loops run at 100 Hz)."""

GOAL_RTF_20 = 300.0
GOAL_RTF_1000 = 40.0
GOAL_VS_PYTHON_1000 = 10.0
GOAL_VS_IRSIM_20 = 10.0


@dataclass(frozen=True)
class Sizing:
    """How one fleet size is measured: an untimed lead-in, then timed chunks of one continuing run.

    Parameters
    ----------
    lead_s : float
        Simulated seconds run untimed first, so the timed chunks see the scenario's steady
        state (vehicles spread out, contacts going on) rather than the quiet start grid.
    chunk_s : float
        Simulated seconds per timed chunk.
    chunks : int
        Timed chunks; the best (and the median) is reported. Many short chunks find the quiet
        moments of a busy machine better than a few long ones.
    python_chunk_s : float
        Simulated seconds per timed chunk of the python loop (it is slow with 1000 vehicles).
    """

    lead_s: float
    chunk_s: float
    chunks: int
    python_chunk_s: float


@dataclass(frozen=True)
class Plan:
    """How long the whole benchmark runs: a :class:`Sizing` per fleet size, and IR-SIM's share."""

    sizes: dict
    irsim_chunk_steps: int
    irsim_chunks: int


# Chunks are short (a few milliseconds of wall time each), so that on a shared machine some of them
# run without being descheduled: the best chunk then estimates the idle machine, the median the busy one.
# 1000-vehicle chunks of 50 ms hold exactly 3 camera frames (60 fps), so chunks do equal work.
FULL = Plan(sizes={20: Sizing(2.0, 0.5, 200, 0.5), 1000: Sizing(1.0, 0.05, 100, 0.02)},
            irsim_chunk_steps=10, irsim_chunks=100)
QUICK = Plan(sizes={20: Sizing(0.5, 0.5, 6, 0.5), 1000: Sizing(0.2, 0.05, 6, 0.02)},
             irsim_chunk_steps=10, irsim_chunks=6)


# --------------------------------------------------------------------------- the scenario
class ArcCommands:
    """Wheel thrusts for a fleet where each vehicle drives its own slowly varying arc.

    Vehicle ``i`` drives at mean thrust ``s_i`` (0.3 to 0.5) along an arc of curvature
    ``k_i(t) = k0_i + k1_i sin(2 pi f_i t + phi_i)``: radii between about 7 and 20 cm,
    turning left or right, changing over 5 to 20 s. On the 13 cm start grid neighbouring
    circles overlap, so vehicles meet now and then, but nobody drives into a wall for long.

    Parameters
    ----------
    n : int
        Number of vehicles.
    seed : int
        Seeds the per-vehicle arcs.
    spec : VehicleSpec
        The vehicle (its axle length turns curvature into a thrust split).
    """

    def __init__(self, n: int, seed: int, spec: VehicleSpec = MICRO_MVP) -> None:
        rng = np.random.default_rng([seed, 7])
        self.k0 = rng.choice([-1.0, 1.0], n) * rng.uniform(8.0, 11.0, n)  # 1/m
        self.k1 = rng.uniform(2.0, 3.0, n)  # 1/m
        self.omega = 2.0 * math.pi * rng.uniform(0.05, 0.2, n)  # rad/s
        self.phase = rng.uniform(0.0, 2.0 * math.pi, n)
        self.mean = rng.uniform(0.3, 0.5, n)
        self.half_axle_m = 0.5 * spec.axle_length_m
        self._out = np.empty((n, 2))

    def __call__(self, t_s: float) -> np.ndarray:
        """Thrusts at time ``t_s`` (seconds), shape (N, 2), ``[left, right]`` in [-1, 1]; reuses one buffer."""
        k = self.k0 + self.k1 * np.sin(self.omega * t_s + self.phase)
        split = self.mean * k * self.half_axle_m
        np.subtract(self.mean, split, out=self._out[:, 0])
        np.add(self.mean, split, out=self._out[:, 1])
        return self._out


# --------------------------------------------------------------------------- the baseline
class PythonLoopSim:
    """The *python loop* baseline: the simulator's physics written one vehicle at a time.

    Same model as ``mvp.sim`` (per-wheel deadband and gain, surface drag, battery drain,
    multiplicative speed noise, first-order motor lag with the exact mean speed over the
    step, the exact arc of paper Eq. 1, footprints clamped inside the arena walls), with
    the ``math`` and ``random`` modules and no numpy in the step. It has **no
    vehicle-vehicle contacts**: it does less work per step than the simulator, so the
    ratios against it are lower bounds.

    Parameters
    ----------
    sim : Simulator
        Copies this simulator's start poses, drawn motor parameters, arena and vehicle.
    """

    def __init__(self, sim: Simulator) -> None:
        m, spec = sim.motors, sim.spec
        self.faults = m.faults
        self.max_w = m.max_wheel_speed_rad_s
        self.n = len(sim.ids)
        self.x, self.y, self.theta = sim.x.tolist(), sim.y.tolist(), sim.theta.tolist()
        self.gain, self.deadband, self.drag = m.gain.tolist(), m.deadband.tolist(), m.drag.tolist()
        self.speed = [[0.0, 0.0] for _ in range(self.n)]
        self.driven_s = [0.0] * self.n
        self.since_refresh_s = 0.0
        self.r, self.axle = spec.wheel_radius_m, spec.axle_length_m
        self.hl, self.hw, self.off = 0.5 * spec.length_m, 0.5 * spec.width_m, -spec.axle_offset_m
        self.arena_w, self.arena_h = sim.arena.width_m, sim.arena.height_m
        self.rng = random.Random(sim.seed)
        self.time_s = 0.0
        self.wall_touches = 0
        self._refresh()

    def _refresh(self) -> None:
        f = self.faults
        self.scale = []
        for k in range(self.n):
            battery = min(max(1.0 - f.battery_drain_per_hour * self.driven_s[k] / 3600.0, 0.0), 1.0)
            common = (1.0 - self.drag[k]) * battery * self.max_w
            g, d = self.gain[k], self.deadband[k]
            self.scale.append([g[0] * common / (1.0 - d[0]), g[1] * common / (1.0 - d[1])])
        self.since_refresh_s = 0.0

    def step(self, thrust: list, h: float) -> None:
        """Advance every vehicle by ``h`` seconds under ``thrust`` (a list of ``[left, right]`` pairs)."""
        f = self.faults
        sigma, lag = f.speed_noise, f.lag_s
        decay = math.exp(-h / lag) if lag > 0 else 0.0
        mean_w = (lag / h) * (1.0 - decay) if lag > 0 else 0.0
        gauss = self.rng.gauss
        r, axle, hl, hw, off = self.r, self.axle, self.hl, self.hw, self.off
        two_pi = 2.0 * math.pi
        for k in range(self.n):
            u, speed, scale, dead = thrust[k], self.speed[k], self.scale[k], self.deadband[k]
            mean = [0.0, 0.0]
            for w in (0, 1):
                mag = max(abs(u[w]) - dead[w], 0.0) * scale[w]
                target = math.copysign(mag, u[w])
                if sigma > 0:
                    target *= 1.0 + sigma * gauss(0.0, 1.0)
                if lag > 0:
                    gap = speed[w] - target
                    mean[w] = target + gap * mean_w
                    speed[w] = target + gap * decay
                else:
                    mean[w] = speed[w] = target
            v = 0.5 * r * (mean[0] + mean[1])
            om = r / axle * (mean[1] - mean[0])
            half = 0.5 * h * om
            chord = v * h * (math.sin(half) / half if half != 0.0 else 1.0)
            heading = self.theta[k] + half
            th = (heading + half + math.pi) % two_pi - math.pi
            x = self.x[k] + chord * math.cos(heading)
            y = self.y[k] + chord * math.sin(heading)
            # walls: keep the footprint's axis-aligned extent inside the arena
            c, s = math.cos(th), math.sin(th)
            cx, cy = x + off * c, y + off * s
            ex, ey = hl * abs(c) + hw * abs(s), hl * abs(s) + hw * abs(c)
            if cx < ex or cx > self.arena_w - ex or cy < ey or cy > self.arena_h - ey:
                self.wall_touches += 1
                cx = min(max(cx, ex), self.arena_w - ex)
                cy = min(max(cy, ey), self.arena_h - ey)
            self.x[k], self.y[k], self.theta[k] = cx - off * c, cy - off * s, th
            if u[0] != 0.0 or u[1] != 0.0:
                self.driven_s[k] += h
        self.time_s += h
        if f.battery_drain_per_hour > 0:
            self.since_refresh_s += h
            if self.since_refresh_s >= 1.0:
                self._refresh()


def check_baseline(n: int = 20, seconds: float = 1.5) -> float:
    """Largest position difference (metres) between the python loop and ``mvp.sim`` without noise or contacts.

    Vehicles start 0.6 m apart in a large arena and drive their arcs; the two must agree to
    rounding, which shows the baseline implements the simulator's model.
    """
    cols = 5
    start = {k + 1: Pose(0.5 + 0.6 * (k % cols), 0.5 + 0.6 * (k // cols), 0.3 * k) for k in range(n)}
    arena = Arena(0.6 * cols + 0.4, 0.6 * math.ceil(n / cols) + 0.4)
    sim = Simulator(n, seed=3, arena=arena, start=start, faults=MotorFaults(speed_noise=0.0))
    base = PythonLoopSim(sim)
    cmds = ArcCommands(n, seed=3)
    for k in range(int(round(seconds / DT_S))):
        u = cmds(k * DT_S)
        sim.thrust[:] = u
        sim.step(DT_S)
        base.step(u.tolist(), DT_S)
    if sim.events:
        raise RuntimeError("baseline check: the vehicles touched; the check scenario must be contact-free")
    return float(max(np.abs(sim.x - np.array(base.x)).max(), np.abs(sim.y - np.array(base.y)).max()))


# --------------------------------------------------------------------------- measurements
@dataclass
class Timing:
    """The timed chunks of one run: best and median wall time, best CPU time, and what was simulated."""

    wall_s: float
    median_wall_s: float
    cpu_s: float
    chunk_sim_s: float
    chunk_steps: int
    total_sim_s: float
    collisions: int = 0
    boundary: int = 0
    stopped: int = 0  # IR-SIM: robots halted by its collision_mode "stop"

    @property
    def steps_per_s(self) -> float:
        return self.chunk_steps / self.wall_s

    @property
    def rtf(self) -> float:
        """Real-time factor of the best chunk: simulated seconds per wall second."""
        return self.chunk_sim_s / self.wall_s

    @property
    def median_rtf(self) -> float:
        return self.chunk_sim_s / self.median_wall_s

    @property
    def cpu_rtf(self) -> float:
        """Real-time factor on this process's CPU time (not slowed by other processes taking the CPU)."""
        return self.chunk_sim_s / self.cpu_s

    @property
    def tick_us(self) -> float:
        return 1e6 * self.wall_s / self.chunk_steps


def timed_chunks(advance: Callable[[int], None], lead_steps: int, chunk_steps: int, chunks: int) -> tuple:
    """Run ``advance(lead_steps)`` untimed, then ``chunks`` timed ``advance(chunk_steps)`` calls.

    Returns ``(best wall s, median wall s, best CPU s)`` over the chunks (CPU: ``process_time``).
    """
    advance(lead_steps)
    walls, cpus = [], []
    for _ in range(chunks):
        w0, c0 = time.perf_counter(), time.process_time()
        advance(chunk_steps)
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return min(walls), statistics.median(walls), min(cpus)


def _steps(seconds: float) -> int:
    return int(round(seconds / DT_S))


def _contacts(sim: Simulator) -> dict:
    kinds = [e.kind for e in sim.events]
    return {"collisions": kinds.count("collision") + sim.log.dropped, "boundary": kinds.count("boundary")}


def raw_simulator(n: int, size: Sizing, seed: int) -> Timing:
    """``Simulator.step(0.01)``, thrusts set in place from the arc commands before each step."""
    sim = Simulator(n, seed=seed)
    cmds = ArcCommands(n, seed)
    thrust, step = sim.thrust, sim.step

    def advance(steps: int) -> None:
        k0 = sim.steps
        for k in range(k0, k0 + steps):
            thrust[:] = cmds(k * DT_S)
            step(DT_S)

    lead, chunk = _steps(size.lead_s), _steps(size.chunk_s)
    best, median, cpu = timed_chunks(advance, lead, chunk, size.chunks)
    return Timing(best, median, cpu, chunk * DT_S, chunk, sim.time_s, **_contacts(sim))


def python_loop(n: int, size: Sizing, seed: int) -> Timing:
    """The python-loop baseline on the same start, motors and commands."""
    base = PythonLoopSim(Simulator(n, seed=seed))
    cmds = ArcCommands(n, seed)
    done = [0]

    def advance(steps: int) -> None:
        for k in range(done[0], done[0] + steps):
            base.step(cmds(k * DT_S).tolist(), DT_S)
        done[0] += steps

    chunk = _steps(size.python_chunk_s)
    chunks = max(3, size.chunks // 2)
    best, median, cpu = timed_chunks(advance, 0, chunk, chunks)
    return Timing(best, median, cpu, chunk * DT_S, chunk, base.time_s, 0, base.wall_touches)


def lab_loop(n: int, size: Sizing, seed: int, use_dict: bool) -> Timing:
    """The lab-style loop: each chunk is one ``for t in fleet.run(hz=100, seconds=chunk)`` loop."""
    fleet = mvp.Fleet.sim(n, seed=seed)
    cmds = ArcCommands(n, seed)
    ids = fleet.ids
    hz = 1.0 / DT_S

    def advance_dict(steps: int) -> None:
        for t in fleet.run(hz=hz, seconds=steps * DT_S):
            poses = fleet.poses()  # noqa: F841 - a lab reads them; these arcs are open loop
            u = cmds(t)
            fleet.drive({vid: (left, right) for vid, (left, right) in zip(ids, u.tolist())})

    def advance_array(steps: int) -> None:
        for t in fleet.run(hz=hz, seconds=steps * DT_S):
            poses = fleet.poses()  # noqa: F841
            fleet.drive(cmds(t))

    try:
        lead, chunk = _steps(size.lead_s), _steps(size.chunk_s)
        best, median, cpu = timed_chunks(advance_dict if use_dict else advance_array, lead, chunk, size.chunks)
        return Timing(best, median, cpu, chunk * DT_S, chunk, fleet.time, **_contacts(fleet.sim))
    finally:
        fleet.close()


def command_cost(n: int, ticks: int, seed: int, use_dict: bool) -> float:
    """Wall seconds per tick of making the commands alone (arcs, plus the dict when ``use_dict``); best of 3."""
    cmds = ArcCommands(n, seed)
    ids = tuple(range(1, n + 1))
    best = math.inf
    for _ in range(3):
        t0 = time.perf_counter()
        for k in range(ticks):
            u = cmds(k * DT_S)
            if use_dict:
                {vid: (left, right) for vid, (left, right) in zip(ids, u.tolist())}
        best = min(best, (time.perf_counter() - t0) / ticks)
    return best


# --------------------------------------------------------------------------- IR-SIM
def import_irsim():
    """``irsim`` or None; its import-time matplotlib back-end probing is kept off the output."""
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            import irsim
    except ImportError:
        return None
    return irsim


def irsim_world(n: int, seed: int, collision_mode: str, folder: Path) -> Path:
    """Write an IR-SIM world: ``n`` diff-drive robots with the microMVP footprint, on mvp's start grid."""
    import yaml  # a dependency of ir-sim

    ref = Simulator(n, seed=seed)
    spec = ref.spec
    states = [[float(x), float(y), float(t)] for x, y, t in zip(ref.x, ref.y, ref.theta)]
    world = {
        "world": {
            "width": ref.arena.width_m,
            "height": ref.arena.height_m,
            "step_time": DT_S,
            "control_mode": "auto",
            "collision_mode": collision_mode,
        },
        "robot": [{
            "number": n,
            "distribution": {"name": "manual"},
            "kinematics": {"name": "diff"},
            "shape": {"name": "rectangle", "length": spec.length_m, "width": spec.width_m},
            "state": states,
            "goal": [[100.0, 100.0, 0.0]] * n,  # never reached: the robots only follow our commands
            "vel_max": [spec.max_speed_m_s, spec.max_turn_rate_rad_s],
            "vel_min": [-spec.max_speed_m_s, -spec.max_turn_rate_rad_s],
        }],
    }
    path = folder / f"world_{collision_mode}.yaml"
    path.write_text(yaml.safe_dump(world, sort_keys=False))
    return path


def irsim_run(irsim, world: Path, n: int, plan: Plan, seed: int) -> Timing:
    """Step a headless IR-SIM world with the same arcs as (v, omega) actions, in timed chunks of steps."""
    try:
        env = irsim.make(str(world), headless=True, log_level="ERROR", seed=seed)
    except TypeError:  # an older ir-sim without ``headless`` / ``seed``: its older switch for no plotting
        env = irsim.make(str(world), display=False, disable_all_plot=True, log_level="ERROR")
    cmds = ArcCommands(n, seed)
    done = [0]

    def advance(steps: int) -> None:
        for k in range(done[0], done[0] + steps):
            v, w = thrusts_to_twist(*cmds(k * DT_S).T)
            env.step([np.array([[a], [b]]) for a, b in zip(v.tolist(), w.tolist())])
        done[0] += steps

    try:
        chunk = plan.irsim_chunk_steps
        best, median, cpu = timed_chunks(advance, 10, chunk, plan.irsim_chunks)
        overlapping = sum(bool(r.collision) for r in env.robot_list)
        frozen = sum(bool(getattr(r, "stop_flag", False)) for r in env.robot_list)
        return Timing(best, median, cpu, chunk * DT_S, chunk, done[0] * DT_S, collisions=overlapping, stopped=frozen)
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            env.end(0)


IRSIM_MODES = (
    ("unobstructed", "collisions ignored: robots drive through each other (less work than mvp)"),
    ("stop", "IR-SIM's default: a robot that collides stops for good"),
    ("contact", "rigid-body contacts resolved (the same work as mvp)"),
)
"""IR-SIM ``world.collision_mode`` values measured, with what each does."""


# --------------------------------------------------------------------------- report
def load_average() -> str:
    """The 1-minute load average, where the OS reports one."""
    return f"{os.getloadavg()[0]:.2f}" if hasattr(os, "getloadavg") else "n/a"


def verdict(measured: float, goal: float) -> str:
    """``PASS``, or ``BELOW GOAL`` with how far below."""
    if measured >= goal:
        return "PASS"
    return f"BELOW GOAL ({measured / goal * 100:.0f} % of goal, {goal / measured:.1f}x short)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a short smoke run (a few seconds)")
    parser.add_argument("--seed", type=int, default=1, help="scenario seed (default 1)")
    parser.add_argument("--no-irsim", action="store_true", help="skip the IR-SIM comparison")
    args = parser.parse_args(argv)
    plan = QUICK if args.quick else FULL
    seed = args.seed
    wall0, cpu0 = time.perf_counter(), time.process_time()

    print(f"mvp {mvp.__version__} simulator benchmark, dt = {DT_S * 1e3:.0f} ms{' (--quick)' if args.quick else ''}")
    print(f"machine: {platform.machine()}, {os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"numpy {np.__version__}, load average {load_average()} at start")
    t0 = time.perf_counter()
    warm = Simulator(20, seed=seed)
    warm.step(DT_S)
    Simulator(200, seed=seed).step(DT_S)  # the grid broad phase compiles separately
    print(f"backend: {warm.backend}; compile or cache load before timing: {time.perf_counter() - t0:.1f} s")
    err = check_baseline()
    print(f"baseline check: python loop vs mvp.sim, 20 vehicles, 1.5 s without noise or contacts: "
          f"max position difference {err:.1e} m")
    print("scenario: each vehicle drives its own slowly varying arc (radius 7-20 cm, mean thrust 0.3-0.5) from the")
    print("  13 cm start grid (1000 vehicles: the larger arena the simulator picks), default motor faults and camera")
    print("timing: after an untimed lead-in, each run is cut into timed chunks; the best chunk is reported and")
    print("  the median next to it")

    results: dict = {}
    for n, size in plan.sizes.items():
        lab_loop(n, Sizing(0.05, 0.01, 1, 0.01), seed, True)  # warm the fleet code path
        results[n] = {
            "raw": raw_simulator(n, size, seed),
            "python": python_loop(n, size, seed),
            "dict": lab_loop(n, size, seed, True),
            "array": lab_loop(n, size, seed, False),
            "cmd_dict_s": command_cost(n, 100, seed, True),
            "cmd_array_s": command_cost(n, 100, seed, False),
        }

    def rtf(t: Timing) -> str:
        return f"{t.rtf:.1f}x" if t.rtf >= 10 else f"{t.rtf:.2f}x"

    print()
    print("a) raw simulator: Simulator(n, seed).step(0.01), thrusts set in place each step")
    print(f"   {'vehicles':>8} {'sim s':>6} {'steps/s':>9} {'x real time':>12} {'(median)':>9} {'us/step':>8}   "
          f"{'python loop steps/s':>19} {'x real time':>12}   {'ratio':>6}")
    for n, r in results.items():
        raw, py = r["raw"], r["python"]
        print(f"   {n:>8} {raw.total_sim_s:>6.1f} {raw.steps_per_s:>9.0f} {rtf(raw):>12} {raw.median_rtf:>8.1f}x "
              f"{raw.tick_us:>8.0f}   {py.steps_per_s:>19.0f} {rtf(py):>12}   {raw.rtf / py.rtf:>5.1f}x")
    print("   python loop: PythonLoopSim in this file, the same motor model and exact arcs one vehicle at a time")
    print("   (math module), arena walls, NO vehicle-vehicle contacts: less work than the simulator, so the ratio")
    print("   is a lower bound")

    print()
    print("b) lab-style loop: for t in fleet.run(hz=100, seconds=S): poses = fleet.poses(); fleet.drive(commands)")
    print(f"   {'vehicles':>8} {'drive() with':>13} {'sim s':>6} {'x real time':>12} {'(median)':>9} {'us/tick':>8} "
          f"{'commands':>9}   {'contact events: vehicle-vehicle / wall':>38}")
    for n, r in results.items():
        for key, label, cmd in (("dict", "dict", r["cmd_dict_s"]), ("array", "(N,2) array", r["cmd_array_s"])):
            t = r[key]
            print(f"   {n:>8} {label:>13} {t.total_sim_s:>6.1f} {rtf(t):>12} {t.median_rtf:>8.1f}x {t.tick_us:>8.0f} "
                  f"{cmd * 1e6:>6.0f} us   {f'{t.collisions} / {t.boundary}':>38}")
    print("   commands: the part of each tick spent making the commands in the benchmark itself (arcs, and the dict);")
    print("   contact events: over the whole run (sim s)")

    irsim_best = irsim_stop = None
    print()
    print("c) IR-SIM: 20 differential-drive robots, microMVP footprint, same start grid and arcs as (v, omega), headless")
    irsim = None if args.no_irsim else import_irsim()
    if args.no_irsim:
        print("   skipped (--no-irsim)")
    elif irsim is None:
        print("   skipped: IR-SIM is not installed; pip install ir-sim (it is in the project's bench extra:")
        print("   pip install -e .[bench]) to compare")
    else:
        print(f"   ir-sim {getattr(irsim, '__version__', '?')}, world.step_time = {DT_S} s, env.step(actions) every step; "
              "no arena walls")
        with tempfile.TemporaryDirectory(prefix="bench_sim_") as tmp:
            for mode, note in IRSIM_MODES:
                world = irsim_world(20, seed, mode, Path(tmp))
                t = irsim_run(irsim, world, 20, plan, seed)
                print(f"   {mode:<13} {t.steps_per_s:>6.0f} steps/s {rtf(t):>7} real time   "
                      f"in collision at the end {t.collisions:>2}, stopped {t.stopped:>2}   {note}")
                if t.stopped == 0 and (irsim_best is None or t.steps_per_s > irsim_best[1].steps_per_s):
                    irsim_best = (mode, t)
                if mode == "stop":
                    irsim_stop = t
        print("   the goal below compares with the fastest mode in which every robot keeps driving")

    r20, r1000 = results[20], results[1000]
    py1000 = r1000["python"]
    rows = [
        ("lab loop, 20 vehicles, dict drive: x real time", r20["dict"].rtf, r20["dict"].cpu_rtf, GOAL_RTF_20),
        ("lab loop, 1000 vehicles, array drive: x real time", r1000["array"].rtf, r1000["array"].cpu_rtf,
         GOAL_RTF_1000),
        ("lab loop, 1000 vehicles, dict drive: x real time", r1000["dict"].rtf, r1000["dict"].cpu_rtf, GOAL_RTF_1000),
        ("lab loop, 1000 vehicles, array drive / python loop", r1000["array"].rtf / py1000.rtf,
         r1000["array"].cpu_rtf / py1000.cpu_rtf, GOAL_VS_PYTHON_1000),
        ("lab loop, 1000 vehicles, dict drive / python loop", r1000["dict"].rtf / py1000.rtf,
         r1000["dict"].cpu_rtf / py1000.cpu_rtf, GOAL_VS_PYTHON_1000),
    ]
    if irsim_best is not None:
        mode, t = irsim_best
        rows.append((f"lab loop, 20 vehicles, dict drive / IR-SIM ({mode})", r20["dict"].rtf / t.rtf,
                     r20["dict"].cpu_rtf / t.cpu_rtf, GOAL_VS_IRSIM_20))
    print()
    print("goals (issue 2): measured on the best wall time; (cpu) the same on this process's CPU time, which")
    print("   estimates an otherwise idle machine when other processes share the CPU")
    print(f"   {'measurement':<58} {'measured':>9} {'(cpu)':>8} {'goal':>8}   verdict")
    for label, measured, cpu, goal in rows:
        text = verdict(measured, goal)
        if (measured >= goal) != (cpu >= goal):
            text += f"; on CPU time: {verdict(cpu, goal)}"
        print(f"   {label:<58} {measured:>8.1f}x {cpu:>7.1f}x {f'>= {goal:g}x':>8}   {text}")
    if irsim_best is None:
        print(f"   {'lab loop, 20 vehicles / IR-SIM':<58} {'-':>9} {'-':>8} {f'>= {GOAL_VS_IRSIM_20:g}x':>8}   "
              "not measured (IR-SIM skipped)")
    if irsim_stop is not None:
        print(f"also: lab loop / IR-SIM in its default collision_mode=stop (robots that collide stop for good): "
              f"{r20['dict'].rtf / irsim_stop.rtf:.1f}x")
    budget_us = 1e6 * DT_S / GOAL_RTF_1000
    dict_tick, dict_cmd = r1000["dict"].tick_us, 1e6 * r1000["cmd_dict_s"]
    print(f"1000 vehicles with a dict: the loop's own arcs and dict cost {dict_cmd:.0f} us of each {dict_tick:.0f} us "
          f"tick, the fleet (drive, poses, physics) {dict_tick - dict_cmd:.0f} us; 40x real time allows {budget_us:.0f} us "
          "in all.")
    print("   A per-vehicle dict is Python objects by the thousand: a 1000-vehicle program drives with an (N, 2) array.")
    print(f"also: raw simulator / python loop at 1000 vehicles {r1000['raw'].rtf / r1000['python'].rtf:.1f}x; "
          f"array drive / dict drive at 1000 vehicles {r1000['array'].rtf / r1000['dict'].rtf:.2f}x")
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    print(f"total {wall:.0f} s; this process had the CPU {100 * cpu / wall:.0f} % of the time (load average "
          f"{load_average()} at the end): other work on the machine lowers the wall-time figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())

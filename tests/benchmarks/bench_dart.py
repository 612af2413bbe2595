"""Benchmark of the DART simulator plugin: physics, actions, scans, whole interactions.

Run: ``.venv/bin/python tests/benchmarks/bench_dart.py [--quick]``. Prints

* physics steps per second at 1 ms and 5 ms (bare ``world.step`` and through the
  controllers' stepper, which adds the per-step Python work),
* wall time per action (restored to the same state before each repetition),
* rays per second and time per scan at 90x90 and 180x180 for both scanner backends,
  and the analytic/DART speed ratio,
* wall time of one full interaction (restore, scan, act, scan) as the collection stage
  runs it, and of a reset, a save_state and a restore_state,
* whether 1 ms and 5 ms time steps give the same action outcomes (the reason for 5 ms).

Timings are best-of-N wall clock on a shared machine: read them as approximate.
"""

from __future__ import annotations

import argparse
import math

from affexp.types import ACTIONS, Scene, SceneObject
from affexp_dart import controllers
from affexp_dart.simulator import DartSimulator
from timing import best_of

MAGNET_X = 0.325
SCENES = {
    "box under magnet": Scene(objects=(SceneObject("box", (0.15, 0.15, 0.2), (MAGNET_X, 0.0), mass=5.0),)),
    "sphere ahead": Scene(objects=(SceneObject("sphere", (0.3,), (0.5, 0.0), mass=1.0),)),
    "box ahead": Scene(objects=(SceneObject("box", (0.3, 0.3, 0.3), (0.6, 0.1), yaw=0.3, mass=8.0),)),
    "loaded": Scene(crane_load=SceneObject("box", (0.12, 0.12, 0.1), (0.0, 0.0), mass=2.0)),
}


def bench_steps(repeat: int) -> None:
    print("\n# physics steps per second (empty scene, robot driving at 0.2 m/s)")
    for dt in (0.001, 0.005):
        sim = DartSimulator(scanner={"rows": 4, "cols": 4, "backend": "analytic"}, physics={"time_step": dt})
        sim.reset(Scene(objects=(SceneObject("sphere", (0.3,), (2.0, 1.0)),)))
        state = sim.save_state()
        w = sim._w  # the benchmark reaches inside on purpose: it times the raw engine
        stepper: controllers.Stepper = sim._stepper
        n = 2000
        r = sim.physics_params.drive.wheel_radius

        def bare() -> None:
            sim.restore_state(state)
            w.robot.wheels[0].setCommand(0, 0.2 / r)
            w.robot.wheels[1].setCommand(0, 0.2 / r)
            for _ in range(n):
                w.world.step(False)

        def stepped() -> None:
            sim.restore_state(state)
            for _ in range(n):
                stepper.step(0.2, 0.2)

        t_bare, t_step = best_of(bare, repeat), best_of(stepped, repeat)
        print(f"dt={dt * 1000:.0f} ms  bare world.step: {n / t_bare:8.0f} steps/s   "
              f"with controller loop: {n / t_step:8.0f} steps/s   (Python overhead x{t_step / t_bare:.2f})")


def bench_actions(repeat: int) -> None:
    print("\n# wall time per action (ms), restored to the same state each time; 5 ms steps")
    sim = DartSimulator(scanner={"rows": 4, "cols": 4, "backend": "analytic"})
    header = "scene".ljust(18) + "".join(a.rjust(14) for a in ACTIONS)
    print(header)
    for name, scene in SCENES.items():
        sim.reset(scene)
        state = sim.save_state()
        row = name.ljust(18)
        for action in ACTIONS:
            def run() -> None:
                sim.restore_state(state)
                sim.act(action)
            t = best_of(run, repeat)
            sim.restore_state(state)
            sim_time = sim.act(action).sim_time - state.time
            row += f"{t * 1000:7.1f} ({sim_time:3.1f}s)"
        print(row)
    print("(in brackets: simulated seconds the action took)")


def bench_scans(repeat: int) -> None:
    print("\n# range scans (noise on), robot at the origin, box-under-magnet scene")
    scene = SCENES["box under magnet"]
    for n in (90, 180):
        times = {}
        for backend in ("dart", "analytic"):
            sim = DartSimulator(scanner={"rows": n, "cols": n, "backend": backend})
            sim.reset(scene)
            times[backend] = best_of(sim.observe, repeat)
        for backend, t in times.items():
            print(f"{n}x{n} {backend:>8}: {t * 1000:7.2f} ms/scan  {n * n / t / 1e6:6.2f} M rays/s")
        print(f"{n}x{n} analytic is x{times['dart'] / times['analytic']:.1f} faster than dart")


def bench_interaction(repeat: int) -> None:
    print("\n# one interaction as collection runs it: restore, scan, act, scan (180x180)")
    for backend in ("dart", "analytic"):
        sim = DartSimulator(scanner={"backend": backend})
        for name in ("box under magnet", "sphere ahead"):
            sim.reset(SCENES[name])
            state = sim.save_state()
            per = {}
            for action in ACTIONS:
                def run() -> None:
                    sim.restore_state(state)
                    sim.observe()
                    sim.act(action)
                    sim.observe()
                per[action] = best_of(run, repeat)
            mean = sum(per.values()) / len(per)
            t_reset = best_of(lambda: sim.reset(SCENES[name]), repeat)
            sim.reset(SCENES[name])
            t_save = best_of(lambda: [sim.save_state() for _ in range(100)], repeat) / 100
            saved = sim.save_state()
            t_restore = best_of(lambda: [sim.restore_state(saved) for _ in range(100)], repeat) / 100
            print(f"{backend:>8} {name:<17} mean {mean * 1000:6.1f} ms/interaction "
                  f"(max {max(per.values()) * 1000:.1f}, {max(per, key=per.get)}); reset {t_reset * 1000:.1f} ms; "
                  f"save {t_save * 1e6:.0f} us, restore {t_restore * 1e6:.0f} us; "
                  f"5 actions per scene -> {(5 * mean + t_reset):.2f} s per scene")


def compare_time_steps() -> None:
    print("\n# do 1 ms and 5 ms steps give the same outcomes? (robot pose, object positions, held)")
    for name, scene in SCENES.items():
        for action in ACTIONS:
            out = []
            for dt in (0.001, 0.005):
                sim = DartSimulator(scanner={"rows": 4, "cols": 4, "backend": "analytic"}, physics={"time_step": dt})
                sim.reset(scene)
                out.append(sim.act(action))
            a, b = out
            pose = max(abs(a.robot_pose[0] - b.robot_pose[0]), abs(a.robot_pose[1] - b.robot_pose[1]))
            yaw = abs(math.degrees(a.robot_pose[2] - b.robot_pose[2]))
            obj = max((math.dist(p.position, q.position) for p, q in zip(a.objects, b.objects)), default=0.0)
            same = a.held == b.held and a.touched == b.touched
            print(f"{name:<17} {action:<13} robot {pose * 100:5.2f} cm {yaw:5.2f} deg  objects {obj * 100:5.2f} cm  "
                  f"held/touched {'same' if same else 'DIFFER'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = parser.parse_args()
    repeat = 2 if args.quick else 5
    bench_steps(repeat)
    bench_actions(repeat)
    bench_scans(repeat)
    bench_interaction(repeat)
    compare_time_steps()


if __name__ == "__main__":
    main()

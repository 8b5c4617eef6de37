"""Cell-model figures: URDF load, FK, IK (closed form / TRAC-IK / numpy DLS), collision queries,
hull sizes and the default cell's reach over a 0.5 m cube on the stage.

Run: ``python bench/cell.py``. Prints tables; timings depend on machine load.
"""

from __future__ import annotations

import time

import fcl
import numpy as np

from planning_core.cell import Cell, default_cell
from planning_core.cell.kinematics import dls_ik
from planning_core.cell.robot import _CACHE, load_robot
from planning_core.collision import fcl_transform

N_IK = 200


def _timeit(fn, n: int) -> float:  # type: ignore[no-untyped-def]
    t0 = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t0) / n


def bench_load() -> None:
    print("\n## URDF load (cold: parse, meshes, hulls, TRAC-IK, closed-form self-test)")
    print(f"{'robot':<22}{'load s':>8}{'IK':>10}{'links':>7}{'mesh tris':>11}{'hull tris':>11}")
    for spec in ("builtin:kuka_kr16", "builtin:abb_irb140"):
        _CACHE.clear()
        t0 = time.perf_counter()
        r = load_robot(spec)
        dt = time.perf_counter() - t0
        tris = sum(len(m.faces) for m in r.collision_meshes)
        hull = sum(len(m.convex_hull.faces) for m in r.collision_meshes)
        print(f"{spec:<22}{dt:>8.3f}{r.ik_backend:>10}{len(r.collision_links):>7}{tris:>11}{hull:>11}")
    t0 = time.perf_counter()
    Cell.build(default_cell())
    t1 = time.perf_counter()
    Cell.build(default_cell())
    t2 = time.perf_counter()
    print(
        f"Cell.build(default_cell()): first {t1 - t0:.3f} s (self-collision pair survey, validation IK), "
        f"again {t2 - t1:.3f} s"
    )


def bench_fk(cell: Cell) -> None:
    arm = cell.arms[0]
    rng = np.random.default_rng(0)
    q = rng.uniform(arm.lower, arm.upper)
    Q = rng.uniform(arm.lower, arm.upper, size=(1000, arm.n_joints))
    print("\n## FK (KR16, numpy chain)")
    print(f"fk(q) single:           {_timeit(lambda: arm.fk(q), 2000) * 1e6:8.1f} us")
    print(f"link_poses(q) single:   {_timeit(lambda: arm.link_poses(q), 2000) * 1e6:8.1f} us")
    print(f"fk batch of 1000:       {_timeit(lambda: arm.fk(Q), 20) * 1e3:8.2f} ms")


def bench_ik(cell: Cell) -> None:
    print(f"\n## IK round trip: {N_IK} random configurations -> FK -> IK (seed home_q)")
    print(f"{'solver':<28}{'success':>9}{'ms/call':>9}")
    rng = np.random.default_rng(1)
    arm = cell.arms[0]
    targets = [arm.fk(rng.uniform(arm.lower, arm.upper)) for _ in range(N_IK)]

    def run(name: str, solve) -> None:  # type: ignore[no-untyped-def]
        ok = 0
        t0 = time.perf_counter()
        for T in targets:
            ok += solve(T) is not None
        dt = (time.perf_counter() - t0) / len(targets)
        print(f"{name:<28}{ok / len(targets):>9.1%}{dt * 1e3:>9.2f}")

    run("KR16 ArmModel.ik (closed)", lambda T: arm.ik(T))
    r = arm.robot
    inv = np.linalg.inv(arm.base_transform)
    run(
        "KR16 TRAC-IK, 8 restarts",
        lambda T: (
            arm.robot.ik_candidates(inv @ T, np.vstack([arm.home_q, rng.uniform(r.lower, r.upper, (7, 6))]))
            or None
        ),
    )
    run(
        "KR16 TRAC-IK, 1 seed",
        lambda T: arm.robot.ik_candidates(inv @ T, arm.home_q[None, :]) or None,
    )

    def dls(T: np.ndarray) -> np.ndarray | None:
        seeds = np.vstack([arm.home_q, rng.uniform(r.lower, r.upper, (7, 6))])
        qs, ok = dls_ik(r.steps, 6, inv @ T, seeds, r.lower, r.upper)
        return qs[ok][0] if ok.any() else None

    run("KR16 numpy DLS, 8 seeds", dls)
    irb = load_robot("builtin:abb_irb140")
    irb_targets = [irb.fk(rng.uniform(irb.lower, irb.upper)) for _ in range(N_IK)]
    ok = 0
    t0 = time.perf_counter()
    for T in irb_targets:
        ok += bool(irb.ik_candidates(T, np.vstack([np.zeros(6), rng.uniform(irb.lower, irb.upper, (7, 6))])))
    print(
        f"{'IRB140 TRAC-IK, 8 restarts':<28}{ok / N_IK:>9.1%}{(time.perf_counter() - t0) / N_IK * 1e3:>9.2f}"
    )
    ok = 0
    t0 = time.perf_counter()
    for T in irb_targets:
        ok += len(irb.analytic_solutions(T, np.zeros(6))) > 0
    dt = (time.perf_counter() - t0) / N_IK
    print(f"{'IRB140 near-closed + polish':<28}{ok / N_IK:>9.1%}{dt * 1e3:>9.2f}")
    # machine-load reference: one 4x4 matmul (about 1 us on an idle core)
    x = np.eye(4)
    print(f"(load reference: 4x4 matmul {_timeit(lambda: x @ x, 20000) * 1e6:.2f} us)")
    far = np.eye(4)
    far[:3, 3] = arm.base_transform[:3, 3] + [2.5, 0, 0.3]
    t_far = _timeit(lambda: arm.ik(far), 200)
    print(f"unreachable pose beyond the reach sphere, ArmModel.ik: {t_far * 1e3:.2f} ms/call")
    near = np.eye(4)
    near[:3, 3] = arm.base_transform[:3, 3] + [0.0, 0.0, 0.05]
    t_near = _timeit(lambda: arm.ik(near), 50)
    print(f"unreachable pose inside the reach sphere, closed form: {t_near * 1e3:.2f} ms/call")
    t_trac = _timeit(lambda: r.ik_candidates(inv @ near, np.zeros((8, 6))), 5)
    print(f"unreachable pose inside the reach sphere, TRAC-IK 8 seeds: {t_trac * 1e3:.1f} ms/call")


def bench_collision(cell: Cell) -> None:
    print("\n## Collision queries (fcl, convex hulls)")
    arm, other = cell.arms
    rng = np.random.default_rng(2)
    Q = rng.uniform(arm.lower, arm.upper, size=(200, arm.n_joints))
    objs = [fcl.CollisionObject(g, fcl.Transform()) for g in arm.collision_geometries]
    other_objs = other.collision_objects(other.home_q)
    req = fcl.CollisionRequest()
    n_pairs = 0
    hits = 0
    t0 = time.perf_counter()
    for q in Q:
        for o, T in zip(objs, arm.link_poses(q), strict=True):
            o.setTransform(fcl_transform(T))
        for k, o in enumerate(objs):
            if k in arm.base_links:
                continue
            for s in [*cell.static_objects, *other_objs]:
                hits += fcl.collide(o, s, req, fcl.CollisionResult())
                n_pairs += 1
    dt = time.perf_counter() - t0
    print(
        f"arm vs static + other arm: {dt / len(Q) * 1e3:.2f} ms per configuration "
        f"({n_pairs // len(Q)} pairs, "
        f"{dt / n_pairs * 1e6:.1f} us per pair incl. FK), {hits / n_pairs:.1%} pairs in contact"
    )
    t0 = time.perf_counter()
    self_hits = sum(arm.in_self_collision(q) for q in Q)
    dt = time.perf_counter() - t0
    print(
        f"self-collision ({len(arm.self_collision_pairs)} pairs): {dt / len(Q) * 1e3:.2f} ms "
        "per configuration, "
        f"{self_hits / len(Q):.1%} of random configurations in self-collision"
    )
    d = fcl.DistanceResult()
    o = objs[-1]
    t = _timeit(lambda: fcl.distance(o, cell.static_objects[1], fcl.DistanceRequest(), d), 500)
    print(f"hull-cylinder distance query: {t * 1e6:.1f} us")


def bench_reach(cell: Cell) -> None:
    print(
        "\n## Reach over a 0.5 m cube on the stage (5x5 points per face, tool 0.15 m, 4 tool yaws, IK only)"
    )
    size, h = 0.5, 0.25
    g = np.linspace(-h * 0.9, h * 0.9, 5)
    zs = np.linspace(0.05, size * 0.95, 5)
    faces = {
        "top": [(np.array([x, y, size]), np.array([0, 0, -1.0])) for x in g for y in g],
        "-x side": [(np.array([-h, y, z]), np.array([1.0, 0, 0])) for y in g for z in zs],
        "+x side": [(np.array([h, y, z]), np.array([-1.0, 0, 0])) for y in g for z in zs],
        "-y side": [(np.array([x, -h, z]), np.array([0, 1.0, 0])) for x in g for z in zs],
    }

    def frame(z: np.ndarray, yaw: float) -> np.ndarray:
        a = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
        x = np.cross(a, z)
        x /= np.linalg.norm(x)
        R = np.stack([x, np.cross(z, x), z], 1)
        c, s = np.cos(yaw), np.sin(yaw)
        return R @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])

    print(f"{'arm':<10}" + "".join(f"{k:>10}" for k in faces))
    for arm in cell.arms:
        row = f"{arm.name:<10}"
        for pts in faces.values():
            ok = 0
            for p, a in pts:
                for yaw in (0, np.pi / 2, np.pi, -np.pi / 2):
                    T = np.eye(4)
                    T[:3, :3] = frame(a, yaw)
                    T[:3, 3] = p - T[:3, :3] @ [0, 0, 0.15]
                    if arm.ik(T) is not None:
                        ok += 1
                        break
            row += f"{ok / len(pts):>10.0%}"
        print(row)


def main() -> None:
    bench_load()
    cell = Cell.build(default_cell())
    bench_fk(cell)
    bench_ik(cell)
    bench_collision(cell)
    bench_reach(cell)


if __name__ == "__main__":
    main()

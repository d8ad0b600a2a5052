"""Synthetic hydrostatic-tank results with known answers, for tests/test_validation.py and
tests/test_report_validation.py (not a test file itself: CTest registers tests/test_*.py only).

tank_result() writes what sphbench.result/1 holds for a tank (run, summary, samples, series),
with the walls issue's fields (run.boundary.pressure, series.wall_force, summary.wall_force,
summary.fluid_weight, series.v_max, series.kinetic_energy) unless `older=True`, as results
written before they existed. Every number the targets judge is set exactly:

    t = t_end k / steps, k = 0..steps; the last fifth is t >= 0.8 t_end
    probe j (height y_j):  1e6 for t < 1 s (nonsense the averages must not see);
                           rho0 g (H - y_j) (1 + errors[j]) + amplitude rho0 g H (-1)^k for
                           1 s <= t < 0.8 t_end; rho0 g (H - y_j) (1 + errors[j]) after
    wall force, body 0:    along g, |F| = W (ratio + spread (k - k_mid) / (k_end - k_mid)) in the last
                           fifth (mean ratio, least ratio - spread, largest ratio + spread), 3 W
                           before; plus 123 N across g (which the ratio must not see); body 1 (an
                           obstacle's slot) 0
    v_max:                 v_end sqrt(g H) (1 + (steps - k) / 10): the last point is v_end sqrt(g H)
    kinetic_energy:        5 before 0.6 t_end, 1 over the fifth before the last, ke_ratio after
    summary.tail (only with tail=(probe errors, force ratio)): the last fifth's means over every
                           measured step, set to rho0 g (H - y_j) (1 + e_j) and the ratio times W
                           along g, apart from the series (which a stride would sample)
"""
import math

RHO0, G, H = 1000.0, 9.81, 0.5
PROBE_Y = (0.0, 0.1, 0.2, 0.3, 0.4)
P_H = RHO0 * G * H


def tank_result(errors=(0.0,) * 5, probe_y=PROBE_Y, solver="wcsph", walls="mirror", dimension=2, t_end=2.0,
                steps=200, ratio=1.0, spread=0.002, v_end=0.01, ke_ratio=0.5, amplitude=0.01, spacing=0.025,
                older=False, tail=None, name=None):
    width = 0.5
    t = [t_end * k / steps for k in range(steps + 1)]
    t_from, t_prev = 0.8 * t_end, 0.6 * t_end
    last = [k for k, tk in enumerate(t) if tk >= t_from]
    k0, k1 = last[0], last[-1]
    k_mid = (k0 + k1) / 2
    down = [0.0] * dimension
    down[1] = -1.0
    weight = RHO0 * G * H * width * (0.2 if dimension == 3 else 1.0)
    pp, wf, vmax, ke = [], [], [], []
    for k, tk in enumerate(t):
        row = []
        for y, e in zip(probe_y, errors):
            base = RHO0 * G * (H - y) * (1 + e)
            if tk < 1.0:
                row.append(1e6)
            elif tk < t_from:
                row.append(base + amplitude * P_H * (-1) ** k)
            else:
                row.append(base)
        pp.append(row)
        r = ratio + spread * (k - k_mid) / (k1 - k_mid) if tk >= t_from else 3.0
        f = [weight * r * d for d in down]
        f[0] += 123.0
        wf.append([f, [0.0] * dimension])
        vmax.append(v_end * math.sqrt(G * H) * (1 + (steps - k) / 10))
        ke.append(ke_ratio if tk >= t_from else (1.0 if tk >= t_prev else 5.0))
    g = [0.0] * dimension
    g[1] = -G
    cont_max = [width, 0.8] + ([0.2] if dimension == 3 else [])
    fluid_max = [width, H] + ([0.2] if dimension == 3 else [])
    probes = [[0.25, y] + ([0.1] if dimension == 3 else []) for y in probe_y]
    scenario = name or f"hydrostatic_{dimension}d"
    run = {"scenario": {"name": scenario, "file": f"scenarios/{scenario}.json"}, "solver": solver, "parameters": {},
           "dimension": dimension, "spacing": spacing, "fluid_particles": 400, "boundary_particles": 200, "seed": 0,
           "boundary": {"volume": "lattice", "layers": 2},
           "physics": {"rest_density": RHO0, "gravity": g, "viscosity": 0.01, "kernel": "cubic_spline"},
           "time": {"end": t_end, "dt": "cfl", "cfl": 0.25},
           "measure": {"samples": 9, "every": 10, "probes": probes, "snapshots": []},
           "container": {"min": [0.0] * dimension, "max": cont_max}, "obstacles": [],
           "fluid": [{"min": [0.0] * dimension, "max": fluid_max, "velocity": [0.0] * dimension}]}
    summary = {"steps": steps, "measured_steps": steps + 1, "sim_time": t_end, "wall_s": 1.0, "fps": 100.0,
               "realtime_factor": 1.0, "density_error_avg": 0.001, "density_error_max": 0.002, "iterations_avg": 0,
               "iterations_max": 0, "max_iterations_hit": 0, "splash_fraction_max": 0.0}
    series = {"t": t, "probe_pressure": pp}
    if not older:
        run["boundary"]["pressure"] = walls
        series.update(wall_force=wf, v_max=vmax, kinetic_energy=ke)
        summary["fluid_weight"] = weight
        summary["wall_force"] = {"bodies": ["container"], "mean": [[sum(w[0][d] for w in wf) / len(wf)
                                                                    for d in range(dimension)]]}
    if tail is not None:
        tail_errors, tail_ratio = tail
        summary["tail"] = {"fraction": 0.2, "t_from": t_from, "measured_steps": 4 * len(last),
                           "probe_pressure_mean": [RHO0 * G * (H - y) * (1 + e) for y, e in zip(probe_y, tail_errors)],
                           "wall_force_mean": [[weight * tail_ratio * d for d in down], [0.0] * dimension]}
    return {"schema": "sphbench.result/1", "status": "ok",
            "context": {"git_commit": "0000000", "threads": 1, "build_type": "Release"},
            "run": run, "summary": summary, "samples": [], "series": series}


def line_rms(errors, probe_y=PROBE_Y):
    """The RMS over the probes of (p - rho0 g (H - y)) / (rho0 g H) of tank_result's settled pressures."""
    return math.sqrt(sum((e * (H - y) / H) ** 2 for y, e in zip(probe_y, errors)) / len(errors))

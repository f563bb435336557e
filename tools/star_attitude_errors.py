#!/usr/bin/env python3
"""Errors of the star sensor's attitude against a simulated flight's truth, for a run folder.

Usage: tools/star_attitude_errors.py RUN_FOLDER TRUTH_PARAMS_OR_SCENARIO_YAML [BOUND_FACTOR]

Reads RUN_FOLDER/attitude.parameters.csv and attitude.history.csv and the scenario's
`attitude:` block from the flight folder's truth_params.yaml (with RA_C_ref_deg, where a
launch_utc override moved C). Prints, against the issue-9 bounds
(times BOUND_FACTOR): C at t_ref (great circle), the worst C(t) and omega_s(t) over the
history, omega_c, rho(0), CRA, SRA and CRA + SRA at t_ref, each with its error in sigmas.
"""
import csv
import math
import sys

import yaml


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def poly(c, t):
    c = c if isinstance(c, list) else [c]
    return sum(a * t**i for i, a in enumerate(c))


def unit(ra, de):
    ra, de = math.radians(ra), math.radians(de)
    return (math.cos(de) * math.cos(ra), math.cos(de) * math.sin(ra), math.sin(de))


def great_circle(a, b):
    u, v = unit(*a), unit(*b)
    dot = sum(x * y for x, y in zip(u, v))
    cross = math.sqrt(sum(x * x for x in (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                                            u[0] * v[1] - u[1] * v[0])))
    return math.degrees(math.atan2(cross, dot))


def wrap180(a):
    return (a + 180.0) % 360.0 - 180.0


def main():
    folder, params = sys.argv[1], sys.argv[2]
    k = float(sys.argv[3]) if len(sys.argv) > 3 else 1.0
    truth = yaml.safe_load(open(params))
    # A flight folder's truth_params.yaml holds its scenario as text; a scenario file is itself.
    a = (yaml.safe_load(truth["scenario"]) if "scenario" in truth else truth)["attitude"]
    t_ref = a["t_ref_s"]
    # A launch_utc override turns C's RA with the Earth; truth_params.yaml records where to.
    ra = a["RA_C_deg"] if isinstance(a["RA_C_deg"], list) else [a["RA_C_deg"]]
    a["RA_C_deg"] = [ra[0] + truth.get("RA_C_ref_deg", poly(ra, t_ref)) - poly(ra, t_ref)] + ra[1:]
    omega_c = a["omega_c_deg_per_s"]
    spin = a["omega_s_deg_per_s"] if isinstance(a["omega_s_deg_per_s"], list) else [
        a["omega_s_deg_per_s"]]

    def cra(t):
        return a["CRA_ref_deg"] + omega_c * (t - t_ref)

    def sra(t):
        x = t - t_ref
        return a["SRA_ref_deg"] + sum(c * x**(i + 1) / (i + 1) for i, c in enumerate(spin))

    p = rows(f"{folder}/attitude.parameters.csv")[0]
    f = lambda name: float(p[name])
    s = lambda name: float(p["sigma_" + name])
    t0 = f("t_ref_s")
    lines = []

    def report(name, error, sigma, bound):
        pulls = error / sigma if sigma > 0 else float("nan")
        ok = "ok" if abs(error) <= k * bound and abs(pulls) <= 3 else "MISSED"
        lines.append(f"{name:28s} error {error:+.3e}  sigma {sigma:.2e}  pull {pulls:+6.2f}  "
                     f"bound {k * bound:.4g}  {ok}")

    c_true = (poly(a["RA_C_deg"], t0), poly(a["DE_C_deg"], t0))
    c_fit = (f("RA_C_deg"), f("DE_C_deg"))
    d = great_circle(c_fit, c_true)
    sigma_c = math.hypot(s("RA_C_deg") * math.cos(math.radians(c_true[1])), s("DE_C_deg"))
    report(f"C({t0:g}) great circle [deg]", d, sigma_c, 0.005)
    report("omega_c [deg/s]", f("omega_c_deg_per_s") - omega_c, s("omega_c_deg_per_s"), 0.0005)
    report("rho(0) [deg]", f("rho_deg") - poly(a["rho_deg"], 0.0), s("rho_deg"), 0.002)
    report(f"CRA({t0:g}) [deg]", wrap180(f("CRA_deg") - cra(t0)), s("CRA_deg"), 0.05)
    report(f"SRA({t0:g}) [deg]", wrap180(f("SRA_deg") - sra(t0)), s("SRA_deg"), 0.05)
    report(f"CRA+SRA({t0:g}) [deg]", wrap180(f("CRA_plus_SRA_deg") - cra(t0) - sra(t0)),
           s("CRA_plus_SRA_deg"), 0.002)
    worst_c, worst_w = (0, 0, 0), (0, 0, 0)
    for r in rows(f"{folder}/attitude.history.csv"):
        t = float(r["t_s"])
        dc = great_circle((float(r["RA_C_deg"]), float(r["DE_C_deg"])),
                          (poly(a["RA_C_deg"], t), poly(a["DE_C_deg"], t)))
        sc = math.hypot(float(r["sigma_RA_C_deg"]) * math.cos(math.radians(float(r["DE_C_deg"]))),
                        float(r["sigma_DE_C_deg"]))
        if dc > worst_c[0]:
            worst_c = (dc, sc, t)
        dw = float(r["omega_s_deg_per_s"]) - poly(spin, t - t_ref)
        if abs(dw) > abs(worst_w[0]):
            worst_w = (dw, float(r["sigma_omega_s_deg_per_s"]), t)
    report(f"C(t) worst, t={worst_c[2]:.0f} s [deg]", worst_c[0], worst_c[1], 0.01)
    report(f"omega_s(t) worst, t={worst_w[2]:.0f} s", worst_w[0], worst_w[1], 0.001)
    print("\n".join(lines))


if __name__ == "__main__":
    main()

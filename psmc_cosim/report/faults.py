"""The report's Faults section: PSMC vs PID on each fault of the Plant FMU, from the Monitor's
fault numbers."""
from __future__ import annotations


from ..cosim import scenarios
from .format import fmt, fmt_settling, time_plot
from .records import CHANGED, FAILS, HOLDS, Claim, Section, max_error, run_param

FAULT_TITLES = {"actuator_loss": "actuator loss", "contact": "contact with a wall", "sensor_noise": "sensor noise"}
FAULT_VARIANTS = (("psmc", "PSMC"), ("pid", "PID"), ("psmc_c2_200", "PSMC, c2 = 200"))
RECOVERY_FORMULA = ("after a fault acting on [t_s, t_f): E = the error q - q_d of largest |.| on [t_s, t_f); "
                    "overshoot and settling time as for a jump dq_d = -E at t_j = t_f, in the window [t_f, end of run]")
RECOVERY_TEX = (r"after a fault acting on $[t_s, t_f)$: $E$ = the error $q - q_d$ of largest $|\cdot|$ on $[t_s, t_f)$; "
                r"overshoot and settling time as for a jump $\Delta q_d = -E$ at $t_j = t_f$, in the window "
                r"$[t_f, t_{end}]$")


def fault_numbers(o, quick):
    """The Faults table's numbers of one run (true q, not the measured one), the Monitor's: the
    fault window (the actuator loss's parameters, the contact's samples with f_contact != 0)."""
    m = o.monitor
    out = dict(peak_u=m["peak_u"], peak_contact=m["peak_contact"], diverged_at=o.diverged_at)
    if m["fault_end_time"] >= 0:
        window = (m["fault_start_time"], m["fault_end_time"])
        recovery = m["recovery_force"]
        out |= dict(window=window, error=m["fault_error"], overshoot=m["recovery_overshoot"],
                    settling=m["recovery_settling"], width=o.t[-1] - window[1], recovery_force=recovery,
                    force=out["peak_contact"] if o.run.scenario == "contact" else recovery)
    else:
        out |= dict(max_error=max_error(o), noise_q=m["noise_q_std"], noise_qd=m["noise_qd_std"],
                    chattering=m["chattering_u"])
    return out


def _fault_quantities(name, n):
    """(quantity, text) rows of one fault for one run's numbers ``n``."""
    if n["diverged_at"] is not None:
        return [("diverged", f"at t = {n['diverged_at']:.3g} s")]
    rows = [("peak |u| (commanded, whole run)", fmt(n["peak_u"], "N"))]
    if name == "contact":
        rows.append(("peak contact force |f_contact|", fmt(n["peak_contact"], "N")))
    if "window" in n:
        t_s, t_f = n["window"]
        rows += [("fault acts", f"{t_s:.4g} <= t < {t_f:.4g} s"), ("largest error E during the fault", fmt(n["error"], "m")),
                 ("peak applied force after the fault ends", fmt(n["recovery_force"], "N")),
                 ("overshoot after the fault ends", fmt(n["overshoot"], "%")),
                 ("2 % settling time after the fault ends", fmt_settling(n["settling"], n["width"]))]
    else:
        rows += [("measured noise std on q / qd", f"{fmt(n['noise_q'], 'm')} / {fmt(n['noise_qd'], 'm/s')}"),
                 ("max |q - q_d| after 1 s (true q)", fmt(n["max_error"], "m")),
                 ("chattering index of u", fmt(n["chattering"], "N/s"))]
    return rows


def fault_table(nums):
    """(header, rows) comparing PSMC, PID (and the PSMC with c2 = 200) on every fault."""
    labels = [label for variant, label in FAULT_VARIANTS if any(f"{f}_{variant}" in nums for f in scenarios.FAULTS)]
    rows = []
    for name in scenarios.FAULTS:
        runs = {label: dict(_fault_quantities(name, nums[f"{name}_{v}"])) for v, label in FAULT_VARIANTS
                if f"{name}_{v}" in nums}
        quantities = dict.fromkeys(q for r in runs.values() for q in r)
        rows += [[FAULT_TITLES[name], q] + [runs.get(label, {}).get(q, "") for label in labels] for q in quantities]
    return ["fault", "quantity"] + labels, rows


def _fault_svgs(res, quick):
    runs = {f: [(label, res[f"{f}_{v}"]) for v, label in FAULT_VARIANTS if f"{f}_{v}" in res] for f in scenarios.FAULTS}
    loss, contact, noise = (runs[f] for f in scenarios.FAULTS)
    return (time_plot([o.signal(f"q - q_d, {label}", "plant.q", "reference.q_d") for label, o in loss], "m",
                      "actuator loss: tracking error") +
            time_plot([o.signal(f"applied force, {label}", "plant.u_applied") for label, o in loss], "N", "actuator loss: u_applied") +
            time_plot([contact[0][1].signal("q_d", "reference.q_d")] +
                      [o.signal(f"q, {label}", "plant.q") for label, o in contact], "m",
                      f"contact: position (wall at q = {run_param(contact[0][1].run, quick, 'plant.q_wall'):g} m)") +
            time_plot([o.signal(f"f_contact, {label}", "plant.f_contact") for label, o in contact], "N", "contact: wall force") +
            time_plot([o.signal(f"q - q_d, {label}", "plant.q", "reference.q_d") for label, o in noise], "m",
                      "sensor noise: tracking error (true q)"))


def fault_verdict(nums):
    """Overdamped (overshoot < 5 %, as for Fig. 5) and a lower force than PID (the peak applied
    force after an actuator loss, the peak force on the wall in contact) on each fault that
    ends, with the paper's gains; else with c2 = 200 where it was run."""
    ending = [f for f in scenarios.FAULTS if "window" in nums[f"{f}_pid"]]

    def ok(key, pid):
        n = nums[key]
        return n["diverged_at"] is None and n["overshoot"] < 5 and n["force"] < nums[pid]["force"]

    if all(ok(f"{f}_psmc", f"{f}_pid") for f in ending):
        return HOLDS
    changed = [f"{f}_psmc_c2_200" if f"{f}_psmc_c2_200" in nums else f"{f}_psmc" for f in ending]
    return CHANGED if all(ok(k, f"{f}_pid") for k, f in zip(changed, ending)) else FAILS


def _fault_number_text(nums):
    parts = []
    for f in (f for f in scenarios.FAULTS if "window" in nums[f"{f}_pid"]):
        cells = [f"{label.replace(', ', ' with ')} {fmt(nums[k]['overshoot'], '%')} / {fmt(nums[k]['force'], 'N')}"
                 for k, label in ((f"{f}_{v}", label) for v, label in FAULT_VARIANTS) if k in nums]
        parts.append(f"{FAULT_TITLES[f]} ({', '.join(cells)})")
    return "overshoot after the fault ends / force: " + "; ".join(parts)


def faults(res, quick):
    """The claim row and the Faults section from the fault runs (scenarios.FAULT_RUNS)."""
    nums = {r.key: fault_numbers(res[r.key], quick) for r in scenarios.FAULT_RUNS}
    claim = Claim("PSMC recovers overdamped and with low force after large errors", "Section I",
                  f"{RECOVERY_FORMULA}; overdamped = overshoot < 5 %; low force = below the PID's: the peak applied "
                  "force after the actuator loss ends, the peak force on the wall in contact", _fault_number_text(nums),
                  fault_verdict(nums), f"{RECOVERY_TEX}; overdamped = overshoot $< 5\\,\\%$; low force = below the PID's: "
                  "the peak applied force after the actuator loss ends, the peak force on the wall in contact")
    text = ("Faults are parameters of the Plant FMU (actuator loss window, one-sided spring-damper wall in its ODE, "
            "seeded Gaussian noise on its outputs q_meas, qd_meas, which the controllers read); every metric uses the true "
            f"q. Recovery: {RECOVERY_TEX}. With the paper's c2 = 10 the surface's error dynamics have a damping ratio "
            "of 0.05 (claims table), so after a large error the PSMC swings past the reference as after the jump of eq. (18); "
            "c2 = 200 (critically damped) makes the recovery overdamped at about the same force. These runs are not part "
            "of the bound tables below: the bounds assume an acting actuator, no contact and exact measurements.")
    section = Section("Faults", "PSMC recovers overdamped and with low force after large errors (Section I)",
                      _fault_svgs(res, quick), text=text, table=fault_table(nums), anchor="faults")
    return claim, section

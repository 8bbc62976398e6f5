#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Prints markdown tables (per clip and mean) from facewire-eval JSON files.

Usage: summarise-evals.py [--plots DIR] EVAL.json...
With --plots, the rate sweep's means over the clips are drawn into DIR, one
PNG per measure (tools/report/make_report.py's plots).
"""
import json
import math
import os
import sys

PAPER_T3 = {"mse1": 0.995, "mse4": 1.738, "mse9": 1.907, "d_energy": 2.866,
            "d_correlation": 0.002, "d_contrast": 0.664, "d_homogeneity": 0.005}
METRICS = list(PAPER_T3)


def fmt(v, digits=3):
    return "n/a" if v is None else f"{v:.{digits}f}"


SWEEP_FIELDS = ["actual_kbps", "psnr_y_db", "ssim_y", "psnr_face_db", "gmsd", "brisque", "fps",
                "landmark_error_iod", "landmark_error_iod_p95", "iris_error_iod", "iris_error_iod_p95"]
SWEEP_SYSTEMS = ["facewire", "libx264", "libsvtav1", "libaom"]


def number(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def sweep_means(runs):
    """{(system, target): {field: mean over clips}, plus 'clips' and 'over' (entries over budget)}."""
    acc = {}
    for _, j in runs:
        for p in j.get("rate_sweep", []):
            if not p.get("ok", True):
                continue
            a = acc.setdefault((p["system"], p["target_kbps"]), {"clips": 0, "over": 0, "vals": {}})
            a["clips"] += 1
            a["over"] += 0 if p.get("within_budget") else 1
            for f in SWEEP_FIELDS:
                if number(p.get(f)):
                    a["vals"].setdefault(f, []).append(p[f])
    out = {}
    for key, a in acc.items():
        m = {f: sum(v) / len(v) for f, v in a["vals"].items()}
        m["clips"], m["over"] = a["clips"], a["over"]
        out[key] = m
    return out


def variant_text(p):
    v = p.get("variant", {})
    text = f"{v.get('width', '?')}px {p.get('fps', 0):g} fps"
    if p["system"] == "facewire":
        text += (f", N={v.get('lookahead')} t={v.get('threshold'):g} q={v.get('quant_step'):g}, "
                 f"texture {v.get('texture_bytes')} B q{v.get('texture_quality')}")
    return text


def print_rate_sweep(runs, plots_dir):
    runs = [(n, j) for n, j in runs if j.get("rate_sweep")]
    if not runs:
        return
    print()
    print("Rate sweep, per clip: each system's best variant by PSNR-Y within 10% of the target "
          "(* over budget: no variant fitted, the cheapest is shown):")
    print()
    print("| clip | target | system | variant | kbit/s | PSNR-Y | SSIM-Y | face PSNR | GMSD | BRISQUE | "
          "landmarks % IOD (p95) | iris % IOD (p95) |")
    print("|" + "---|" * 12)
    for name, j in runs:
        pts = sorted((p for p in j["rate_sweep"] if p.get("ok", True)),
                     key=lambda p: (p["target_kbps"], SWEEP_SYSTEMS.index(p["system"])
                                    if p["system"] in SWEEP_SYSTEMS else 9))
        for p in pts:
            star = "" if p.get("within_budget") else "*"
            print(f"| {name} | {p['target_kbps']:g} | {p['system']} | {variant_text(p)} | "
                  f"{p['actual_kbps']:.2f}{star} | {fmt(p.get('psnr_y_db'), 2)} | {fmt(p.get('ssim_y'))} | "
                  f"{fmt(p.get('psnr_face_db'), 2)} | {fmt(p.get('gmsd'))} | {fmt(p.get('brisque'), 1)} | "
                  f"{fmt(p.get('landmark_error_iod'), 2)} ({fmt(p.get('landmark_error_iod_p95'), 1)}) | "
                  f"{fmt(p.get('iris_error_iod'), 2)} ({fmt(p.get('iris_error_iod_p95'), 1)}) |")
        ref = j.get("rate_sweep_reference", {})
        if number(ref.get("brisque")):
            print(f"| {name} | – | input | – | – | – | – | – | – | {ref['brisque']:.1f} | – | – |")
    means = sweep_means(runs)
    print()
    print(f"Rate sweep, mean over {len(runs)} clips (over: clips where no variant fitted the budget):")
    print()
    print("| target | system | kbit/s | over | PSNR-Y | SSIM-Y | face PSNR | GMSD | BRISQUE | fps | "
          "landmarks % IOD (p95) | iris % IOD (p95) |")
    print("|" + "---|" * 12)
    for (system, target) in sorted(means, key=lambda k: (k[1], SWEEP_SYSTEMS.index(k[0])
                                                          if k[0] in SWEEP_SYSTEMS else 9)):
        m = means[(system, target)]
        g = m.get
        print(f"| {target:g} | {system} | {fmt(g('actual_kbps'), 2)} | {m['over']}/{m['clips']} | "
              f"{fmt(g('psnr_y_db'), 2)} | {fmt(g('ssim_y'))} | {fmt(g('psnr_face_db'), 2)} | {fmt(g('gmsd'))} | "
              f"{fmt(g('brisque'), 1)} | {fmt(g('fps'), 1)} | {fmt(g('landmark_error_iod'), 2)} "
              f"({fmt(g('landmark_error_iod_p95'), 1)}) | {fmt(g('iris_error_iod'), 2)} "
              f"({fmt(g('iris_error_iod_p95'), 1)}) |")
    refs = [j["rate_sweep_reference"]["brisque"] for _, j in runs
            if number(j.get("rate_sweep_reference", {}).get("brisque"))]
    if refs:
        print()
        print(f"BRISQUE of the inputs themselves: mean {sum(refs) / len(refs):.1f}.")
    if plots_dir:
        sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tools", "report"))
        import make_report  # noqa: E402  (matplotlib, Debian's python3)
        doc = {"rate_sweep": [dict(v, system=s, target_kbps=t, ok=True) for (s, t), v in means.items()]}
        os.makedirs(plots_dir, exist_ok=True)
        for name, _ in make_report.plot_rate_sweep(doc, plots_dir):
            print(f"plot: {os.path.join(plots_dir, name)}", file=sys.stderr)


def main(argv):
    plots_dir = None
    if len(argv) >= 2 and argv[0] == "--plots":
        plots_dir, argv = argv[1], argv[2:]
    paths = argv
    runs = [(os.path.basename(p).rsplit(".", 1)[0], json.load(open(p))) for p in paths]
    print("| clip | frames | faces missing | V interp | keyframe kbit/s | KEYFRAME bytes | "
          "MSE1 key | MSE1 interp | MSE1 diff % | face PSNR key | interp | baseline | SSIM interp |")
    print("|" + "---|" * 13)
    agg = {k: [] for k in ("v", "kbps", "mse_diff", "gain", "bytes")}
    for name, j in runs:
        k, i, b = j["modes"]["key"], j["modes"]["interp"], j["baseline"]
        diff = abs(i["mse1"] - k["mse1"]) / k["mse1"] * 100
        gain = i["psnr_face_db"] - b["psnr_face_db"]
        agg["v"].append(i["volume_ratio"])
        agg["kbps"].append(i["keyframe_kbps"])
        agg["mse_diff"].append(diff)
        agg["bytes"].append(i["keyframe_payload_bytes_mean"])
        if not name.endswith("d0"):
            agg["gain"].append(gain)
        print(f"| {name} | {j['frames']} | {j['faces']['missing']} | {i['volume_ratio']:.3f} | "
              f"{i['keyframe_kbps']:.2f} | {i['keyframe_payload_bytes_mean']:.1f} | {k['mse1']:.1f} | "
              f"{i['mse1']:.1f} | {diff:.2f} | {k['psnr_face_db']:.2f} | {i['psnr_face_db']:.2f} | "
              f"{b['psnr_face_db']:.2f} | {i['ssim']:.3f} |")
    mean = lambda xs: sum(xs) / len(xs) if xs else float("nan")
    print()
    print(f"mean V interp {mean(agg['v']):.3f} (max {max(agg['v']):.3f}); "
          f"mean keyframe stream {mean(agg['kbps']):.2f} kbit/s; mean KEYFRAME datagram "
          f"{mean(agg['bytes']):.1f} bytes; MSE1 interp vs key: mean {mean(agg['mse_diff']):.2f}% "
          f"(max {max(agg['mse_diff']):.2f}%); face PSNR gain over baseline on moving clips: "
          f"mean {mean(agg['gain']):.2f} dB (min {min(agg['gain']) if agg['gain'] else float('nan'):.2f})")
    print()
    print("Table 3a analogue, |F(interp) - F(key)| / F(key) in %, mean over clips (paper in brackets):")
    print()
    print("| " + " | ".join(METRICS) + " |")
    print("|" + "---|" * len(METRICS))
    row = []
    for m in METRICS:
        vals = []
        for _, j in runs:
            k, i = j["modes"]["key"][m], j["modes"]["interp"][m]
            if k:
                vals.append(abs(i - k) / abs(k) * 100)
        row.append(f"{mean(vals):.3f} ({PAPER_T3[m]})")
    print("| " + " | ".join(row) + " |")
    print()
    print("Table 4 analogue, interp vs input, mean (std) per clip:")
    print()
    print("| clip | " + " | ".join(METRICS) + " |")
    print("|" + "---|" * (len(METRICS) + 1))
    for name, j in runs:
        i = j["modes"]["interp"]
        print(f"| {name} | " + " | ".join(f"{fmt(i[m], 4)} ({fmt(i['std'][m], 4)})" for m in METRICS) + " |")
    print()
    print("| clip | analysis ms/frame (median) | track | detect | detector runs | decision ns | reconstruct ms |")
    print("|---|---|---|---|---|---|---|")
    for name, j in runs:
        t = j["timing"]
        print(f"| {name} | {t['analysis_ms_per_frame']:.2f} | {t['analysis_track_ms_per_frame']:.2f} | "
              f"{t['analysis_detect_ms_per_frame']:.2f} | {t['detector_runs']} | {t['keyframe_decision_ns']:.0f} | "
              f"{t['reconstruct_ms_per_frame']:.2f} |")
    if any("codecs" in j for _, j in runs):
        print()
        print("Conventional codecs at facewire's bits: per budget, each encoder's best variant "
              "(size/fps) by PSNR-Y among those within 10% of the target rate, vs facewire interp:")
        print()
        print("| clip | budget | target kbit/s | facewire PSNR-Y / face PSNR / SSIM | "
              "x264 best: variant, kbit/s, PSNR-Y / face PSNR / SSIM | AV1 best: variant, kbit/s, PSNR-Y / face PSNR / SSIM |")
        print("|---|---|---|---|---|---|")
        for name, j in runs:
            if "codecs" not in j:
                continue
            i = j["modes"]["interp"]
            for budget in ("total", "keyframes"):
                rows = [c for c in j["codecs"] if c.get("budget", "total") == budget and c["ok"]]
                if not rows:
                    continue
                target = rows[0]["target_kbps"]
                cells = []
                for enc in (("libx264",), ("libsvtav1", "libaom-av1")):
                    cand = [c for c in rows if c["encoder"] in enc and c["actual_kbps"] <= 1.1 * target]
                    if not cand:
                        low = min((c for c in rows if c["encoder"] in enc), key=lambda c: c["actual_kbps"], default=None)
                        cells.append("none within budget" + (f" (lowest {low['actual_kbps']:.1f})" if low else ""))
                        continue
                    b = max(cand, key=lambda c: c["psnr_y_db"] or 0)
                    cells.append(f"{b['encoder']} {b['width']}px {b['fps']:g} fps, {b['actual_kbps']:.1f}, "
                                 f"{fmt(b['psnr_y_db'], 2)} / {fmt(b['psnr_face_db'], 2)} / {fmt(b['ssim'])}")
                print(f"| {name} | {budget} | {target:.2f} | {fmt(i['psnr_y_db'], 2)} / {fmt(i['psnr_face_db'], 2)} / "
                      f"{fmt(i['ssim'])} | " + " | ".join(cells) + " |")
    print_rate_sweep(runs, plots_dir)


if __name__ == "__main__":
    main(sys.argv[1:])

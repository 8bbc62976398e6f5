#!/usr/bin/python3
# SPDX-License-Identifier: MIT
"""Prints markdown tables (per clip and mean) from facewire-eval JSON files."""
import json
import os
import sys

PAPER_T3 = {"mse1": 0.995, "mse4": 1.738, "mse9": 1.907, "d_energy": 2.866,
            "d_correlation": 0.002, "d_contrast": 0.664, "d_homogeneity": 0.005}
METRICS = list(PAPER_T3)


def fmt(v, digits=3):
    return "n/a" if v is None else f"{v:.{digits}f}"


def main(paths):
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


if __name__ == "__main__":
    main(sys.argv[1:])

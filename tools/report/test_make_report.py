# SPDX-License-Identifier: MIT
# Tests make_report.py on a synthetic eval JSON: files written, numbers right, text escaped.
"""Run with: /usr/bin/python3 -m unittest discover -s tools/report -p 'test_*.py'"""

import html.parser
import json
import os
import struct
import subprocess
import sys
import tempfile
import unittest
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
SCRIPT = os.path.join(HERE, "make_report.py")
sys.path.insert(0, HERE)
import make_report  # noqa: E402

VOID = {"meta", "img", "br", "hr", "link", "input"}


def tiny_png(path, rgb):
    """A 4x4 PNG of one colour, written without any imaging library."""
    w = h = 4
    raw = b"".join(b"\x00" + bytes(rgb) * w for _ in range(h))

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))

    with open(path, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
                + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


class TagBalance(html.parser.HTMLParser):
    """Checks that every non-void element is closed, in order."""

    def __init__(self):
        super().__init__()
        self.stack, self.errors, self.srcs = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for k in ("src", "href"):
            if k in a:
                self.srcs.append(a[k])
        if tag not in VOID:
            self.stack.append(tag)

    def handle_endtag(self, tag):
        if not self.stack or self.stack[-1] != tag:
            self.errors.append(f"unexpected </{tag}> with open {self.stack[-3:]}")
        else:
            self.stack.pop()


def mode(keyframes, scale):
    m = {"keyframes": keyframes, "volume_ratio": keyframes / 300.0,
         "wire_bytes": {"texture": 25000, "keyframes": 3900, "total": 28900}, "keyframe_kbps": 5.1,
         "mse1": 40.0 * scale, "mse4": 9.0 * scale, "mse9": 2.0 * scale, "d_energy": 0.004 * scale,
         "d_correlation": 0.02 * scale, "d_contrast": 0.05 * scale, "d_homogeneity": 0.01 * scale,
         "psnr_db": 27.0 / scale, "psnr_y_db": 28.5 / scale, "psnr_face_db": 24.25 / scale,
         "ssim": 0.9 / scale}
    m["std"] = {k: v / 10 for k, v in m.items() if isinstance(v, float) and k != "volume_ratio"}
    return m


def synthetic():
    frames = 300
    return {
        "input": "clip<script>alert(1)</script>&.mp4", "frames": frames, "width": 512, "height": 512,
        "fps": 30.0,
        "settings": {"lookahead": 5, "threshold": 4.0, "threshold_mode": "px", "quant_step": 0.5,
                     "mesh": "builtin"},
        "faces": {"found": 298, "missing": 2},
        "modes": {"key": mode(300, 1.0), "interp": mode(89, 1.02)},
        "baseline": {k: v for k, v in mode(1, 1.5).items() if k not in ("wire_bytes", "keyframe_kbps")},
        "timing": {"analysis_ms_per_frame": 3.1, "keyframe_decision_ns": 120,
                   "reconstruct_ms_per_frame": 1.4},
        "per_frame": {"keyframe": [1 if i % 3 == 0 else 0 for i in range(frames)],
                      "psnr_face_key": [24.0 + 0.01 * i for i in range(frames)],
                      "psnr_face_interp": [23.8 + 0.01 * i for i in range(frames)],
                      "psnr_face_baseline": [18.0 for _ in range(frames)]},
        "sweep": [{"lookahead": n, "threshold": t, "volume_ratio": 0.5 - 0.04 * t + 0.01 * n,
                   "mse1": 30 + t, "psnr_face_db": 25 - 0.2 * t, "keyframe_kbps": 8 - t}
                  for n in (3, 5, 7) for t in (2.0, 3.0, 4.0, 6.0)],
        "codecs": [{"encoder": e, "width": 256, "height": 256, "fps": 15.0, "target_kbps": r,
                    "actual_kbps": r * 1.05, "ok": True, "psnr_y_db": 25 + r / 2 + i, "ssim": 0.85,
                    "psnr_face_db": 22.0, "mse1": 50.0}
                   for i, e in enumerate(("libx264", "libsvtav1")) for r in (4.0, 8.0, 16.0)]
        + [{"encoder": "libaom-av1", "width": 128, "height": 128, "fps": 7.5, "target_kbps": 4.0,
            "ok": False, "error": "encoder not built"}],
        "samples": [{"frame": 10, "input": "frames/000010_input.png", "key": "frames/000010_key.png",
                     "interp": "frames/000010_interp.png", "baseline": "frames/000010_baseline.png"}],
    }


class ReportTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = self.tmp.name

    def tearDown(self):
        self.tmp.cleanup()

    def run_script(self, doc):
        src = os.path.join(self.dir, "eval")
        os.makedirs(os.path.join(src, "frames"), exist_ok=True)
        for i, kind in enumerate(make_report.SAMPLE_KINDS):
            tiny_png(os.path.join(src, "frames", f"000010_{kind}.png"), (60 * i, 100, 200))
        path = os.path.join(src, "eval.json")
        with open(path, "w") as f:
            json.dump(doc, f)
        out = os.path.join(self.dir, "report")
        r = subprocess.run([sys.executable, SCRIPT, "--json", path, "--out", out],
                           capture_output=True, text=True, timeout=120)
        self.assertEqual(r.returncode, 0, r.stderr)
        with open(os.path.join(out, "index.html"), encoding="utf-8") as f:
            return out, f.read()

    def test_full_report(self):
        out, page = self.run_script(synthetic())
        for name in ("per_frame_psnr_face.png", "sweep_volume_ratio.png", "sweep_mse1.png",
                     "sweep_psnr_face.png", "rate_quality.png"):
            p = os.path.join(out, name)
            self.assertTrue(os.path.isfile(p), name)
            with open(p, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", name)
            self.assertIn(f'src="{name}"', page)

        # Table 3: |40.8 - 40| / 40 = 2.000 % for MSE1, beside the paper's 0.995.
        self.assertIn("<td>2.000</td>", page)
        for paper in ("0.995", "1.738", "1.907", "2.866", "0.002", "0.664", "0.005"):
            self.assertIn(f'<td class="paper">{paper}</td>', page)
        # Table 4: interp mean (std) and the paper's.
        self.assertIn("40.8000 (4.0800)", page)
        self.assertIn("4.9450 (2.6169)", page)
        self.assertIn("0.0016 (0.0013)", page)
        # Volume and bits: 28900 bytes over 10 s = 23.12 kbit/s.
        self.assertIn("<td>23.12</td>", page)
        self.assertIn("<td>28,900</td>", page)
        self.assertIn("V = 0.30 at threshold 4 px", page)
        # Quality table and timing.
        self.assertIn("24.250 (2.425)", page)
        self.assertIn("<td>3.100</td>", page)
        # Faces, settings, codec failure.
        self.assertIn("298 / 2", page)
        self.assertIn("threshold_mode", page)
        self.assertIn('<td class="bad">failed: encoder not built</td>', page)

        # Escaped, never raw.
        self.assertNotIn("<script>", page)
        self.assertIn("clip&lt;script&gt;alert(1)&lt;/script&gt;&amp;.mp4", page)

        # Valid structure, every link relative and present.
        parser = TagBalance()
        parser.feed(page)
        parser.close()
        self.assertEqual(parser.errors, [])
        self.assertEqual(parser.stack, [])
        self.assertTrue(page.startswith("<!DOCTYPE html>"))
        for ref in parser.srcs:
            self.assertFalse(os.path.isabs(ref) or "://" in ref, ref)
            self.assertTrue(os.path.isfile(os.path.join(out, ref)), ref)
        self.assertIn("frames/000010_interp.png", parser.srcs)

    def test_minimal_json_skips_sections(self):
        out, page = self.run_script({"input": "a.mp4", "frames": 10, "fps": 25.0})
        self.assertIn("a.mp4", page)
        self.assertNotIn("Table 3a", page)
        self.assertNotIn("Threshold sweep", page)
        self.assertFalse(os.path.exists(os.path.join(out, "rate_quality.png")))
        self.assertFalse(os.path.exists(os.path.join(out, "sweep_mse1.png")))

    def test_missing_sample_and_odd_values(self):
        doc = synthetic()
        doc["samples"][0]["baseline"] = "frames/nope.png"
        doc["modes"]["key"]["psnr_db"] = float("inf")
        out, page = self.run_script(doc)
        self.assertIn("(missing)", page)
        self.assertIn("∞", page)

    def test_bad_json_is_an_error(self):
        path = os.path.join(self.dir, "bad.json")
        with open(path, "w") as f:
            f.write("{not json")
        r = subprocess.run([sys.executable, SCRIPT, "--json", path, "--out", os.path.join(self.dir, "o")],
                           capture_output=True, text=True, timeout=60)
        self.assertEqual(r.returncode, 1)
        self.assertIn("cannot read", r.stderr)

    def test_eval_extras_preferred(self):
        # facewire-eval also writes duration_s, total_kbps and nulls for unmeasurable metrics.
        doc = synthetic()
        doc["duration_s"] = 20.0
        doc["modes"]["interp"]["total_kbps"] = 11.5
        doc["modes"]["interp"]["ssim"] = None
        doc["per_frame"]["psnr_face_interp"][5] = None
        doc["faces"]["base_frame"] = 3
        total, _ = make_report.facewire_rates(doc)
        self.assertAlmostEqual(total, 11.5)
        out, page = self.run_script(doc)
        self.assertIn("<td>11.50</td>", page)
        self.assertIn("(20.0 s)", page)
        self.assertIn("base (texture) frame", page)

    def test_helpers(self):
        self.assertAlmostEqual(make_report.relative_loss(1.01, 1.0), 1.0)
        self.assertIsNone(make_report.relative_loss(1.0, 0.0))
        total, key = make_report.facewire_rates(synthetic())
        self.assertAlmostEqual(total, 23.12)
        self.assertAlmostEqual(key, 5.1)


def sweep_entry(system, rate, psnr, fps=30.0, **extra):
    e = {"system": system, "target_kbps": rate, "actual_kbps": rate * 0.97, "within_budget": True,
         "ok": True, "psnr_y_db": psnr, "ssim_y": 0.8 + psnr / 1000, "psnr_face_db": psnr - 3,
         "gmsd": 0.2 - psnr / 500, "brisque": 40.0, "fps": fps, "landmark_error_iod": 3.0,
         "iris_error_iod": 6.0, "variant": {"width": 128, "height": 128, "fps": fps}}
    e.update(extra)
    return e


class RateSweepTest(unittest.TestCase):
    setUp, tearDown, run_script = ReportTest.setUp, ReportTest.tearDown, ReportTest.run_script

    def sweep_doc(self):
        doc = synthetic()
        doc["rate_sweep"] = [sweep_entry(s, r, 20 + i + r / 4, fps=30.0 if s == "facewire" else 7.5)
                             for i, s in enumerate(make_report.SWEEP_SYSTEMS) for r in (16.0, 2.0, 4.0)]
        doc["rate_sweep"].append({"system": "libaom", "target_kbps": 8.0, "actual_kbps": 0.0, "ok": False,
                                  "error": "encoder libaom-av1 not available"})
        doc["rate_sweep_reference"] = {"brisque": 21.5}
        return doc

    def test_one_plot_per_measure(self):
        out, page = self.run_script(self.sweep_doc())
        for field, _, _ in make_report.SWEEP_MEASURES:
            name = f"rate_sweep_{field}.png"
            path = os.path.join(out, name)
            self.assertTrue(os.path.isfile(path), name)
            with open(path, "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", name)
            self.assertIn(f'src="{name}"', page)
        self.assertIn("Rate sweep", page)
        self.assertIn("failed: encoder libaom-av1 not available", page)
        self.assertIn("21.5", page)

    def test_points_grouped_and_sorted_by_rate(self):
        groups = make_report.sweep_points(self.sweep_doc())
        self.assertEqual([s for s, _ in groups], make_report.SWEEP_SYSTEMS)
        for _, pts in groups:
            self.assertEqual([p["target_kbps"] for p in pts], [2.0, 4.0, 16.0])

    def test_missing_measure_skips_its_plot(self):
        doc = self.sweep_doc()
        for p in doc["rate_sweep"]:
            p.pop("brisque", None)
            p["iris_error_iod"] = None
        out, page = self.run_script(doc)
        self.assertFalse(os.path.exists(os.path.join(out, "rate_sweep_brisque.png")))
        self.assertFalse(os.path.exists(os.path.join(out, "rate_sweep_iris_error_iod.png")))
        self.assertTrue(os.path.exists(os.path.join(out, "rate_sweep_gmsd.png")))

    def test_no_sweep_no_section(self):
        out, page = self.run_script(synthetic())
        self.assertNotIn("Rate sweep", page)
        self.assertFalse(os.path.exists(os.path.join(out, "rate_sweep_psnr_y_db.png")))


if __name__ == "__main__":
    unittest.main()

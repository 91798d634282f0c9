#!/usr/bin/env python3
"""Many frames: what one process saves over a process per frame.

    VOXRAY=target/release/voxray PYTHON=target/python-venv/bin/python \\
        python3 benches/batch.py [--calls 100] [--out DIR]

On the chest CT (../shared/data/ct_lung1_pyradiomics/lung1_image.nrrd),
DRRs (`--mode average`, 256x256, elevation 0, 10 degrees apart), measured
one after another in this one run (never beside another job: 2 cores):

1. the per-frame overhead of Python: `Renderer.render` against `voxray
   bench`'s own frame wall time, same scene and camera (medians);
2. 36 DRRs: one `voxray render --orbit 36` call, one Python process with
   one Renderer (`render_many`), both also with `--integration exact` and
   `--integration voxels` (plastimatch's own model: nearest voxels, Siddon),
   36 `voxray render` calls, and
   `plastimatch drr -a 36 -N 10` (exact and uniform) when it is installed;
3. N DRRs (`--calls`, 100): one Python Renderer against N CLI calls;
4. `--rounds` (5) interleaved rounds of the 36 voxel-box DRRs: one CLI
   call, one Python Renderer and plastimatch `-i exact` in turn, each
   ratio from one round (the figure #16 asks for, on a noisy box).

Prints a markdown table; writes batch.json to --out.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CT = REPO.parent / "shared/data/ct_lung1_pyradiomics/lung1_image.nrrd"
VOXRAY = os.environ.get("VOXRAY", str(REPO / "target/release/voxray"))
PYTHON = os.environ.get("PYTHON", str(REPO / "target/python-venv/bin/python"))
SCENE = ["--mode", "average", "--size", "256x256", "--elevation", "0", "-q"]


def wall(cmd, **kw):
    start = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, **kw)
    return time.perf_counter() - start


def python(code):
    """Runs `code` in the package's Python; its last stdout line is JSON."""
    out = subprocess.run([PYTHON, "-c", code], check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_rows(args, repeat, steps=("--steps", "0.5")):
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "bench.json"
        subprocess.run(
            [VOXRAY, "bench", *args, *steps, "--repeat", str(repeat), "--json", report],
            check=True,
            stdout=subprocess.DEVNULL,
        )
        return json.loads(report.read_text())


def python_frame_ms(volume, options, repeat):
    """The median wall time of `Renderer.render(options)` on `volume` (a
    Python expression), after one frame that builds what the scene needs."""
    return python(f"""
import json, time, statistics, voxray
r = voxray.Renderer({volume})
o = dict({options}, elevation=0, step=0.5)
r.render(**o)
t = []
for _ in range({repeat}):
    s = time.perf_counter(); r.render(**o); t.append((time.perf_counter() - s) * 1e3)
print(json.dumps(statistics.median(t)))
""")


def small_overhead(repeat):
    """The same on a frame of a few ms (a 64³ head, MIP, 64²): the
    overhead in ms, where the frame's own noise is small."""
    rows = bench_rows(["--phantom", "head", "--phantom-size", "64", "--mode", "mip", "--size", "64x64",
                       "--elevation", "0", "-q"], repeat)
    ours = python_frame_ms('voxray.phantom("head", 64)', 'mode="mip", size=(64, 64)', repeat)
    row = next(r for r in rows if not r["skip"])  # --skip auto: off for MIP
    return {"bench_wall_ms": row["median_wall_ms"], "python_ms": ours}


def overhead(repeat):
    rows = bench_rows([CT, *SCENE], repeat)
    # The row with skipping as `--skip auto` chooses it (off, for average).
    row = next(r for r in rows if not r["skip"])
    ours = python_frame_ms(f"voxray.load({str(CT)!r})", 'mode="average", size=(256, 256)', repeat)
    on = next(r for r in rows if r["skip"])
    boxes = bench_rows([CT, *SCENE, "--integration", "voxels"], repeat, steps=())
    return {
        "bench_wall_ms": row["median_wall_ms"],
        "bench_wall_ms_with_skip": on["median_wall_ms"],
        "bench_wall_ms_voxels": next(r for r in boxes if not r["skip"])["median_wall_ms"],
        "python_ms": ours,
    }


def orbit_python(n, integration="sampled"):
    return python(f"""
import json, time
start = time.perf_counter()
import voxray
r = voxray.Renderer(voxray.load({str(CT)!r}))
ready = time.perf_counter()
stack = r.render_many(voxray.orbit({n}, elevation=0), mode="average", size=(256, 256),
                      integration={integration!r})
done = time.perf_counter()
assert stack.shape == ({n}, 256, 256, 4)
print(json.dumps({{"process_s": done - start, "frames_s": done - ready}}))
""")


def cli_calls(n, tmp):
    start = time.perf_counter()
    for i in range(n):
        azimuth = str(30 + 360 * i / n)
        subprocess.run(
            [VOXRAY, "render", CT, *SCENE, "--azimuth", azimuth, "-o", Path(tmp) / f"c{i:03d}.png"],
            check=True,
        )
    return time.perf_counter() - start


def isocenter():
    """The CT's centre in its LPS (DICOM) frame, from `voxray info`: the
    point plastimatch's gantry turns about (its default, the origin of the
    frame, lies outside this CT: every ray would miss)."""
    info = json.loads(subprocess.run([VOXRAY, "info", CT], check=True, capture_output=True).stdout)
    return [info["origin"][a] + (info["dims"][a] - 1) * info["spacing"][a] / 2 for a in range(3)]


def plastimatch(algorithm, tmp):
    if shutil.which("plastimatch") is None:
        return None
    out = Path(tmp) / f"pm_{algorithm}"
    out.mkdir(exist_ok=True)
    centre = " ".join(f"{v:.3f}" for v in isocenter())
    cmd = ["plastimatch", "drr", "-t", "raw", "-r", "256 256", "-a", "36", "-N", "10", "-o", centre]
    return wall([*cmd, "-i", algorithm, "-O", str(out / "drr"), str(CT)])


def rounds(n, tmp):
    """#16's figure: `n` rounds, each one `--orbit 36 --integration voxels`
    call, one Python Renderer (voxels) and one `plastimatch drr -i exact`
    in turn, so that each ratio compares runs seconds apart."""
    frames = Path(tmp) / "rounds"
    frames.mkdir()
    out = {"cli_s": [], "python_s": [], "plastimatch_s": []}
    for i in range(n):
        out["cli_s"].append(wall([VOXRAY, "render", CT, *SCENE, "--orbit", "36",
                                  "--integration", "voxels", "-o", frames / "%03d.png"]))
        out["python_s"].append(orbit_python(36, "voxels")["process_s"])
        out["plastimatch_s"].append(plastimatch("exact", tmp))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--calls", type=int, default=100)
    ap.add_argument("--repeat", type=int, default=15)
    ap.add_argument("--out", type=Path, default=Path(tempfile.gettempdir()) / "voxray-batch")
    ap.add_argument("--rounds", type=int, default=5,
                    help="interleaved rounds of the 36 voxel-box DRRs against plastimatch")
    ap.add_argument("--only", choices=["overhead", "orbit", "plastimatch", "many", "rounds"],
                    help="re-measure one part, keeping the others from --out's batch.json")
    a = ap.parse_args()
    if a.rounds < 1:
        ap.error("--rounds takes 1 or more")
    a.out.mkdir(parents=True, exist_ok=True)
    saved = a.out / "batch.json"
    r = json.loads(saved.read_text()) if a.only and saved.exists() else {}
    wanted = lambda part: a.only in (None, part)  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        if wanted("overhead"):
            r["overhead"] = overhead(a.repeat)
            r["small_overhead"] = small_overhead(4 * a.repeat)
        if wanted("orbit"):
            frames = Path(tmp) / "orbit"
            frames.mkdir()
            r["cli_orbit36_s"] = wall([VOXRAY, "render", CT, *SCENE, "--orbit", "36", "-o", frames / "%03d.png"])
            r["cli_orbit36_exact_s"] = wall([VOXRAY, "render", CT, *SCENE, "--orbit", "36",
                                             "--integration", "exact", "-o", frames / "%03d.png"])
            r["python_orbit36"] = orbit_python(36)
            r["python_orbit36_exact"] = orbit_python(36, "exact")
            r["cli_orbit36_voxels_s"] = wall([VOXRAY, "render", CT, *SCENE, "--orbit", "36",
                                              "--integration", "voxels", "-o", frames / "%03d.png"])
            r["python_orbit36_voxels"] = orbit_python(36, "voxels")
            r["cli_calls36_s"] = cli_calls(36, tmp)
        if wanted("plastimatch"):
            r["plastimatch_exact36_s"] = plastimatch("exact", tmp)
            r["plastimatch_uniform36_s"] = plastimatch("uniform", tmp)
        if wanted("rounds") and shutil.which("plastimatch") is None:
            print("rounds: plastimatch is not installed (apt-get install plastimatch); skipped",
                  file=sys.stderr)
        elif wanted("rounds"):
            r["rounds"] = rounds(a.rounds, tmp)
        if wanted("many"):
            r[f"python_{a.calls}"] = orbit_python(a.calls)
            r[f"cli_calls{a.calls}_s"] = cli_calls(a.calls, tmp)
    saved.write_text(json.dumps(r, indent=2))
    print("| | time | |\n|---|---|---|")
    for row in table(r, a.calls):
        print("| " + " | ".join(row) + " |")
    return 0


def table(r, calls):
    """The rows of `r` that were measured (a part not run is left out)."""
    pm = r.get("plastimatch_exact36_s")
    vs_pm = lambda s: f"{pm / s:.2f}× plastimatch" if pm else ""  # noqa: E731
    rows = {
        "overhead": lambda o=r.get("overhead"): [
            ("warm DRR frame, `voxray bench` (render wall)", f"{o['bench_wall_ms']:.1f} ms", ""),
            ("warm DRR frame, `voxray bench --skip on`", f"{o['bench_wall_ms_with_skip']:.1f} ms", ""),
            ("warm DRR frame over voxel boxes, `voxray bench --integration voxels`",
             f"{o['bench_wall_ms_voxels']:.1f} ms", ""),
            ("warm DRR frame, Python `Renderer.render`", f"{o['python_ms']:.1f} ms",
             f"overhead {o['python_ms'] - o['bench_wall_ms']:+.1f} ms"),
        ],
        "small_overhead": lambda o=r.get("small_overhead"): [
            ("warm 64² MIP of a 64³ head, `voxray bench`", f"{o['bench_wall_ms']:.2f} ms", ""),
            ("warm 64² MIP of a 64³ head, Python", f"{o['python_ms']:.2f} ms",
             f"overhead {o['python_ms'] - o['bench_wall_ms']:+.2f} ms"),
        ],
        "cli_orbit36_s": lambda: [
            ("36 DRRs: one `voxray render --orbit 36`", f"{r['cli_orbit36_s']:.2f} s", vs_pm(r["cli_orbit36_s"])),
            ("36 DRRs: one Python process, one Renderer",
             f"{r['python_orbit36']['process_s']:.2f} s ({r['python_orbit36']['frames_s']:.2f} s of frames)",
             vs_pm(r["python_orbit36"]["process_s"])),
            ("36 DRRs: 36 `voxray render` calls", f"{r['cli_calls36_s']:.2f} s", ""),
        ],
        "cli_orbit36_exact_s": lambda: [
            ("36 DRRs integrated exactly: one `voxray render --orbit 36 --integration exact`",
             f"{r['cli_orbit36_exact_s']:.2f} s", vs_pm(r["cli_orbit36_exact_s"])),
            ("36 DRRs integrated exactly: one Python Renderer",
             f"{r['python_orbit36_exact']['process_s']:.2f} s ({r['python_orbit36_exact']['frames_s']:.2f} s of frames)",
             vs_pm(r["python_orbit36_exact"]["process_s"])),
        ],
        "cli_orbit36_voxels_s": lambda: [
            ("36 DRRs over voxel boxes: one `voxray render --orbit 36 --integration voxels`",
             f"{r['cli_orbit36_voxels_s']:.2f} s", vs_pm(r["cli_orbit36_voxels_s"])),
            ("36 DRRs over voxel boxes: one Python Renderer",
             f"{r['python_orbit36_voxels']['process_s']:.2f} s ({r['python_orbit36_voxels']['frames_s']:.2f} s of frames)",
             vs_pm(r["python_orbit36_voxels"]["process_s"])),
        ],
        "rounds": lambda o=r.get("rounds"): [
            (f"36 DRRs over voxel boxes, {len(o['cli_s'])} interleaved rounds: `--orbit 36` / Python / plastimatch `-i exact`",
             " / ".join(f"{min(o[k]):.2f}–{max(o[k]):.2f} s" for k in ("cli_s", "python_s", "plastimatch_s")),
             "per round: CLI {} ×, Python {} × plastimatch's time".format(
                 *(f"{min(v):.2f}–{max(v):.2f}" for v in (
                     [c / p for c, p in zip(o[k], o["plastimatch_s"])] for k in ("cli_s", "python_s"))))),
        ],
        "plastimatch_exact36_s": lambda: [
            ("36 DRRs: `plastimatch drr -i exact`", f"{pm:.2f} s" if pm else "not installed", ""),
            ("36 DRRs: `plastimatch drr -i uniform`",
             f"{r['plastimatch_uniform36_s']:.2f} s" if r["plastimatch_uniform36_s"] else "not installed", ""),
        ],
        f"python_{calls}": lambda: [
            (f"{calls} DRRs: one Python Renderer", f"{r[f'python_{calls}']['process_s']:.2f} s", ""),
            (f"{calls} DRRs: {calls} `voxray render` calls", f"{r[f'cli_calls{calls}_s']:.2f} s",
             f"{r[f'cli_calls{calls}_s'] / r[f'python_{calls}']['process_s']:.1f}× the Renderer"),
        ],
    }
    return [row for key, make in rows.items() if key in r for row in make()]


if __name__ == "__main__":
    sys.exit(main())

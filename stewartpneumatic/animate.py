"""3-D animation of the Stewart platform from a recorded run: the base, the six legs (cylinder
barrels coloured by the rod force leg[i].F or the chamber pressure difference p_p - p_n, with a
colour bar), the pistons at their positions in the cylinders, the rods, and the platform.

    python -m stewartpneumatic.animate results/default_scenario.csv -o results/anim.gif
    python -m stewartpneumatic.animate results/study.trajectories.parquet --run 17 -o run17.mp4
    python -m stewartpneumatic.animate --live --duration 3 -o results/live.gif --stills 0.5,1.5
    python -m stewartpneumatic.animate --live --plant two --duration 3 -o results/live_two.gif

Input: a table (CSV or Parquet; or a DataFrame / structured array from the API) with 'time' and
'pose.x' .. 'pose.gamma' [m, rad]; optional 'leg[i].F' [N], 'leg[i].p_p', 'leg[i].p_n' [Pa]
(for --color dp) and 'leg[i].x_pos' [m] (without it the piston is drawn at d - d_min, the rod's
compliance neglected).  The geometry (r_A, r_B, theta_A, theta_B, d_min, d_max) is the FMU's
default unless given.  The FMU (for --live and the geometry): --fmu PATH or --plant default|two
(dist/StewartPneumatic.fmu, or the two-chamber dist/StewartPneumaticTwoChamber.fmu, docs/model.md
8.5, through stewartpneumatic.plant.plant_fmu; the two have the same geometry), not both.  MP4
needs ffmpeg (Debian: apt-get install ffmpeg); without it an .mp4 request writes a GIF (Pillow)
and says so.

Drawing (base frame, z up): barrel of leg i from the base joint a_i along the leg's unit vector
s_i, of length CAP + stroke (stroke = d_max - d_min); the piston at a_i + s_i (CAP + x_pos); the
rod from the piston to the platform joint p + R b_i.  The platform is a filled green hexagon
through the platform joints (PLATFORM_RGB, a colour the diverging colour map does not use, so a
test can find it in a frame).  The joints are small dark dots at a_i and p + R b_i; a joint
resting on its stop (its stop moment leg[i].M_A or leg[i].M_B > 0 in the table, docs/model.md
6.1) is drawn as a large red dot (CONTACT_RGB: pure red, brighter than the colour map's red end).
"""
import argparse
import math
import shutil
from pathlib import Path

import numpy as np

from .closed_loop import N_LEGS, POSE_NAMES, geometry, rotation
from .extras import require, require_or_exit
from .plant import FMU_PATH, PLANTS, plant_fmu

CAP = 0.05                      # barrel length beyond the stroke [m] (drawing only)
PLATFORM_RGB = (0.0, 0.62, 0.0)
CONTACT_RGB = (1.0, 0.0, 0.0)   # a joint on its stop; coolwarm's reddest is (0.71, 0.02, 0.15)
JOINT_RGB = (0.2, 0.2, 0.2)
BASE_RGB = (0.35, 0.35, 0.35)
GEOMETRY_NAMES = ("r_A", "r_B", "theta_A", "theta_B", "d_min", "d_max")


def default_geometry(fmu=FMU_PATH, overrides=None):
    """Geometry parameters: the FMU's start values, overridden by overrides."""
    from fmpy import read_model_description
    md = read_model_description(str(fmu))
    par = {v.name: float(v.start) for v in md.modelVariables if v.name in GEOMETRY_NAMES}
    par.update({k: float(v) for k, v in (overrides or {}).items() if k in GEOMETRY_NAMES})
    return par


def load_trajectory(path, run=None):
    """A pandas DataFrame from a CSV or Parquet file; for a study's trajectories file, the rows of
    run (run_id)."""
    import pandas as pd
    path = Path(path)
    df = pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    if "run_id" in df:
        runs = sorted(df["run_id"].unique())
        if run is None:
            if len(runs) > 1:
                raise ValueError(f"{path} holds runs {runs[:10]}...: choose one with run=")
            run = runs[0]
        df = df[df["run_id"] == run]
        if df.empty:
            raise ValueError(f"run {run} is not in {path}")
    return df.reset_index(drop=True)


class Scene:
    """The platform's kinematic picture at one pose: joint positions, leg unit vectors, pistons."""

    def __init__(self, par):
        self.par = par
        self.a, self.b = geometry(par)
        self.stroke = par["d_max"] - par["d_min"]

    def at(self, pose, x_pos=None):
        R = rotation(pose[3], pose[4], pose[5])
        top = np.asarray(pose[:3]) + self.b @ R.T           # platform joints, base frame
        D = top - self.a
        d = np.linalg.norm(D, axis=1)
        s = D / d[:, None]
        if x_pos is None:
            x_pos = d - self.par["d_min"]
        x_pos = np.clip(np.asarray(x_pos, float), 0.0, self.stroke)
        barrel_end = self.a + s * (CAP + self.stroke)
        piston = self.a + s * (CAP + x_pos)[:, None]
        return {"top": top, "barrel_end": barrel_end, "piston": piston, "centre": top.mean(axis=0)}


def _leg_values(df, color):
    legs = range(1, N_LEGS + 1)
    if color == "force":
        if not all(f"leg[{i}].F" in df for i in legs):
            return None, ""
        return np.stack([np.asarray(df[f"leg[{i}].F"], float) for i in legs], axis=1), "rod force leg[i].F [N]"
    if color == "dp":
        if not all(f"leg[{i}].p_p" in df and f"leg[{i}].p_n" in df for i in legs):
            raise ValueError("--color dp needs the columns leg[i].p_p and leg[i].p_n")
        v = np.stack([np.asarray(df[f"leg[{i}].p_p"], float) - np.asarray(df[f"leg[{i}].p_n"], float)
                      for i in legs], axis=1)
        return v * 1e-5, "chamber pressure difference p_p - p_n [bar]"
    raise ValueError("color must be 'force' or 'dp'")


class Animator:
    """Draws frames of one run with matplotlib's 3-D axes (fixed camera and limits)."""

    def __init__(self, df, par, color="force", size=(6.4, 5.6), dpi=80, elev=18, azim=-60, title=None):
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib import cm, colors
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        self.df = df
        self.t = np.asarray(df["time"], float)
        self.pose = np.stack([np.asarray(df[f"pose.{n}"], float) for n in POSE_NAMES], axis=1)
        self.x_pos = (np.stack([np.asarray(df[f"leg[{i}].x_pos"], float) for i in range(1, N_LEGS + 1)], axis=1)
                      if all(f"leg[{i}].x_pos" in df for i in range(1, N_LEGS + 1)) else None)
        self.values, self.value_label = _leg_values(df, color)
        # the joints on their stops (n x 6 per joint kind), when the table has the stops' moments
        legs = range(1, N_LEGS + 1)
        self.contact = {J: (np.stack([np.asarray(df[f"leg[{i}].M_{J}"], float) > 0 for i in legs], axis=1)
                            if all(f"leg[{i}].M_{J}" in df for i in legs) else None) for J in ("A", "B")}
        self.scene = Scene(par)
        self.dpi = dpi
        self.fig = plt.figure(figsize=size, dpi=dpi)
        ax = self.ax = self.fig.add_subplot(projection="3d", computed_zorder=False)
        r = max(par["r_A"], par["r_B"]) * 1.15
        zmax = float(np.max(self.pose[:, 2])) + 0.1
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
        ax.set_zlim(0.0, max(zmax, par["d_max"]))
        ax.set_box_aspect((2 * r, 2 * r, max(zmax, par["d_max"])), zoom=0.95)
        self.fig.subplots_adjust(left=0.0, right=0.9, bottom=0.0, top=1.0)
        ax.view_init(elev=elev, azim=azim)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        a = self.scene.a
        ax.add_collection3d(Poly3DCollection([a], facecolors=[BASE_RGB], edgecolors="k", alpha=1.0, zorder=0))
        vmax = float(np.nanmax(np.abs(self.values))) if self.values is not None else 1.0
        self.norm = colors.Normalize(-vmax or -1.0, vmax or 1.0)
        self.cmap = matplotlib.colormaps["coolwarm"]
        if self.values is not None:
            sm = cm.ScalarMappable(norm=self.norm, cmap=self.cmap)
            self.fig.colorbar(sm, ax=ax, shrink=0.6, pad=0.12, label=self.value_label)
        g = self.scene.at(self.pose[0], None if self.x_pos is None else self.x_pos[0])
        self.barrels = [ax.plot(*np.stack([a[i], g["barrel_end"][i]]).T, lw=7, solid_capstyle="butt",
                                color="0.6", zorder=2)[0] for i in range(N_LEGS)]
        self.rods = [ax.plot(*np.stack([g["piston"][i], g["top"][i]]).T, lw=2.5, color="0.15", zorder=3)[0]
                     for i in range(N_LEGS)]
        self.pistons = ax.plot(*g["piston"].T, "s", ms=5, color="k", zorder=4)[0]
        self.platform = Poly3DCollection([g["top"]], facecolors=[PLATFORM_RGB], edgecolors=[PLATFORM_RGB],
                                         alpha=1.0, zorder=5)
        ax.add_collection3d(self.platform)
        self.joints = {"A": ax.plot(*a.T, "o", ms=3, color=JOINT_RGB, zorder=6)[0],
                       "B": ax.plot(*g["top"].T, "o", ms=3, color=JOINT_RGB, zorder=6)[0]}
        self.on_stop = {J: ax.plot([], [], [], "o", ms=9, color=CONTACT_RGB, zorder=7)[0] for J in ("A", "B")}
        self.label = ax.text2D(0.02, 0.95, "", transform=ax.transAxes, fontsize=10)
        if title:
            ax.set_title(title, fontsize=10)

    def draw(self, k):
        """Update the artists to sample k."""
        g = self.scene.at(self.pose[k], None if self.x_pos is None else self.x_pos[k])
        a = self.scene.a
        for i in range(N_LEGS):
            seg = np.stack([a[i], g["barrel_end"][i]])
            self.barrels[i].set_data_3d(seg[:, 0], seg[:, 1], seg[:, 2])
            if self.values is not None:
                self.barrels[i].set_color(self.cmap(self.norm(self.values[k, i])))
            rod = np.stack([g["piston"][i], g["top"][i]])
            self.rods[i].set_data_3d(rod[:, 0], rod[:, 1], rod[:, 2])
        self.pistons.set_data_3d(g["piston"][:, 0], g["piston"][:, 1], g["piston"][:, 2])
        self.platform.set_verts([g["top"]])
        self.joints["B"].set_data_3d(g["top"][:, 0], g["top"][:, 1], g["top"][:, 2])
        for J, where in (("A", a), ("B", g["top"])):
            on = self.contact[J][k] if self.contact[J] is not None else np.zeros(N_LEGS, bool)
            self.on_stop[J].set_data_3d(where[on, 0], where[on, 1], where[on, 2])
        self.label.set_text(f"t = {self.t[k]:.2f} s   z = {self.pose[k, 2] * 1e3:.1f} mm")
        return (self.barrels + self.rods + [self.pistons, self.platform, self.label]
                + list(self.joints.values()) + list(self.on_stop.values()))

    def project(self, point):
        """Pixel (column, row from the top) of a base-frame point in a frame as written."""
        from mpl_toolkits.mplot3d import proj3d
        self.fig.canvas.draw()
        x, y, _ = proj3d.proj_transform(*point, self.ax.get_proj())
        px, py = self.ax.transData.transform((x, y))
        h = self.fig.get_size_inches()[1] * self.dpi
        return float(px), float(h - py)

    def frame_indices(self, fps):
        """Samples nearest to t0, t0 + 1/fps, ... up to the end."""
        n = int(math.floor((self.t[-1] - self.t[0]) * fps + 1e-9)) + 1
        times = self.t[0] + np.arange(n) / fps
        return np.clip(np.searchsorted(self.t, times - 1e-9), 0, len(self.t) - 1)

    def close(self):
        import matplotlib.pyplot as plt
        plt.close(self.fig)


def animate(source, out, *, run=None, color="force", fps=20, stills=(), par=None, fmu=FMU_PATH,
            dpi=80, title=None, log=print):
    """Write the animation of a run to out (.gif, or .mp4 if ffmpeg is installed) and stills
    <out stem>_t<time>.png at the given times [s].  source: a CSV/Parquet path, a DataFrame, a
    structured array or a sweep StudyResult-like (DataFrame of one run).  Returns a dict:
    'path' (the file written), 'frames' (their count), 'stills' (paths), 'frame_times'."""
    require("animate", "stewartpneumatic.animate")
    import pandas as pd
    from matplotlib import animation

    if isinstance(source, (str, Path)):
        df = load_trajectory(source, run)
    elif isinstance(source, np.ndarray):
        df = pd.DataFrame.from_records(source)
    else:
        df = source.reset_index(drop=True)
    par = default_geometry(fmu, par) if par is None or not all(k in par for k in GEOMETRY_NAMES) else par
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        out = out.with_suffix(".gif")
        if log:
            log(f"ffmpeg is not installed (Debian: apt-get install ffmpeg): writing {out} instead")
    anim = Animator(df, par, color=color, dpi=dpi, title=title)
    try:
        idx = anim.frame_indices(fps)
        writer = (animation.FFMpegWriter(fps=fps, bitrate=1800) if out.suffix == ".mp4"
                  else animation.PillowWriter(fps=fps))
        with writer.saving(anim.fig, str(out), dpi=dpi):
            for k in idx:
                anim.draw(k)
                writer.grab_frame()
        still_paths = []
        for ts in stills:
            k = int(np.argmin(np.abs(anim.t - ts)))
            anim.draw(k)
            p = out.with_name(f"{out.stem}_t{anim.t[k]:.2f}.png")
            anim.fig.savefig(p, dpi=dpi)
            still_paths.append(p)
        return {"path": out, "frames": len(idx), "stills": still_paths, "frame_times": anim.t[idx]}
    finally:
        anim.close()


def main(argv=None):
    require_or_exit("animate", "python -m stewartpneumatic.animate")
    ap = argparse.ArgumentParser(prog="python -m stewartpneumatic.animate", description=__doc__.split("\n\n")[0])
    ap.add_argument("source", nargs="?", type=Path, help="results file (CSV or Parquet) with time and pose.* columns")
    ap.add_argument("--run", type=int, help="run_id in a study's trajectories file")
    ap.add_argument("--live", action="store_true", help="simulate the default closed loop now and animate it")
    ap.add_argument("--duration", type=float, default=5.0, help="--live: simulated time [s]")
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE", help="--live: an FMU parameter")
    ap.add_argument("-o", "--out", type=Path, default=Path("results/animation.gif"), help=".gif or .mp4")
    ap.add_argument("--color", choices=("force", "dp"), default="force",
                    help="colour the legs by rod force or chamber pressure difference")
    ap.add_argument("--fps", type=float, default=20)
    ap.add_argument("--dpi", type=int, default=80)
    ap.add_argument("--stills", default="", help="comma-separated times [s] for PNG stills")
    which = ap.add_mutually_exclusive_group()
    which.add_argument("--fmu", type=Path, help="the plant FMU's path (default: the default plant)")
    which.add_argument("--plant", choices=PLANTS, help="the plant by name: default (StewartPneumatic.fmu) or "
                                                       "two (StewartPneumaticTwoChamber.fmu, docs/model.md 8.5)")
    a = ap.parse_args(argv)
    a.fmu = a.fmu if a.fmu is not None else plant_fmu(a.plant or "default")
    sets = {k: float(v) for k, v in (s.split("=", 1) for s in a.set)}
    stills = [float(x) for x in a.stills.split(",") if x.strip()]
    if a.live:
        from .closed_loop import run_closed_loop
        extra = [f"leg[{i}].{q}" for q in ("p_p", "p_n", "x_pos", "M_A", "M_B") for i in range(1, N_LEGS + 1)]
        r = run_closed_loop(a.duration, fmu_path=a.fmu, start_values=sets, extra_outputs=extra)
        print(f"simulated the default closed loop on {Path(a.fmu).name} to t = {r.end_time:g} s")
        if r.ended_early:
            print(f"the run ended early at t = {r.end_time:g} s ({r.status}): {r.reason}")
        source = r.rec
    elif a.source:
        source = a.source
    else:
        ap.error("give a results file or --live")
    res = animate(source, a.out, run=a.run, color=a.color, fps=a.fps, stills=stills,
                  par=default_geometry(a.fmu, sets), fmu=a.fmu, dpi=a.dpi)
    print(f"wrote {res['path']} ({res['frames']} frames)" + "".join(f"\nwrote {p}" for p in res["stills"]))
    return res


if __name__ == "__main__":
    main()

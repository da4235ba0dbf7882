"""stewartpneumatic.animate: the 3-D animation written from a short results file.

The results file is a pure heave (z rising 0.56 -> 0.72 m in 1 s, the other pose coordinates at
0, the rod forces a ramp), written as CSV like examples/default_scenario.py writes its results.
The test reads the GIF back: the frame count, and the platform (the only green in the picture)
where the pose puts it: its pixel centroid is the projection of the platform's centre through
the figure's own 3-D projection, and it moves up the picture as z rises.
"""
import numpy as np
import pytest
from PIL import Image, ImageSequence

from stewartpneumatic import animate as an
from stewartpneumatic.closed_loop import POSE_NAMES

DURATION, FPS = 1.0, 10


def _heave_results(path):
    import pandas as pd
    t = np.arange(0, DURATION + 1e-9, 1e-3)
    df = pd.DataFrame({"time": t})
    for n in POSE_NAMES:
        df[f"pose.{n}"] = 0.0
    df["pose.z"] = 0.56 + 0.16 * t / DURATION
    for i in range(1, 7):
        df[f"leg[{i}].F"] = 80.0 + 40.0 * t * (-1) ** i
    df.to_csv(path, index=False)
    return df


def _green_centroid(frame):
    rgb = np.asarray(frame.convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    mask = (g > 110) & (r < 70) & (b < 70)       # PLATFORM_RGB = (0, 158, 0); nothing else is green
    rows, cols = np.nonzero(mask)
    return mask.sum(), cols.mean(), rows.mean()


@pytest.fixture(scope="module")
def heave_gif(tmp_path_factory, fmu_path):
    d = tmp_path_factory.mktemp("anim")
    df = _heave_results(d / "heave.csv")
    res = an.animate(d / "heave.csv", d / "heave.gif", fps=FPS, stills=(0.5,), fmu=fmu_path, log=None)
    return res, df


def test_file_and_frame_count(heave_gif):
    res, _ = heave_gif
    assert res["path"].exists() and res["path"].suffix == ".gif"
    n_expected = int(DURATION * FPS) + 1          # t = 0, 0.1, ..., 1.0
    assert res["frames"] == n_expected
    with Image.open(res["path"]) as im:
        assert im.n_frames == n_expected          # every frame differs (the time stamp), none merged
    assert np.allclose(res["frame_times"], np.arange(n_expected) / FPS, atol=1e-9)
    assert len(res["stills"]) == 1 and res["stills"][0].exists()


def test_platform_drawn_where_the_pose_puts_it(heave_gif, fmu_path):
    res, df = heave_gif
    par = an.default_geometry(fmu_path)
    with Image.open(res["path"]) as im:
        frames = [f.copy() for f in ImageSequence.Iterator(im)]
    anim = an.Animator(df, par)      # the same figure size, dpi and camera as the written frames
    try:
        rows = []
        for frame, j in zip(frames, anim.frame_indices(FPS)):
            n, cx, cy = _green_centroid(frame)
            assert n > 500                                   # the platform is visible
            anim.draw(j)
            ex, ey = anim.project(anim.scene.at(anim.pose[j])["centre"])
            # the pixel centroid of the projected hexagon vs the projection of its centre: equal
            # up to the perspective foreshortening and the GIF's pixel grid (measured < 0.6 px)
            assert abs(cx - ex) < 2 and abs(cy - ey) < 2, (j, cx, cy, ex, ey)
            rows.append(cy)
    finally:
        anim.close()
    # z rises in every frame, so the platform moves up the picture (rows count from the top):
    # 160 mm of heave, measured 28 px at this size
    assert np.all(np.diff(rows) < 0)
    assert rows[0] - rows[-1] > 20


def test_dp_colouring_needs_pressures(heave_gif, fmu_path, tmp_path):
    _, df = heave_gif
    with pytest.raises(ValueError, match="p_p"):
        an.animate(df, tmp_path / "x.gif", color="dp", fmu=fmu_path, log=None)


def test_live_run_on_the_two_chamber_plant(tmp_path, two_chamber_fmu, fmu_path, capsys):
    """--live --plant two: the default closed loop simulated on the two-chamber FMU (docs/model.md
    8.5) and animated, coloured by its chamber pressure difference; --plant and --fmu together are
    refused."""
    out = tmp_path / "live_two.gif"
    res = an.main(["--live", "--plant", "two", "--duration", "0.3", "--fps", "10", "--color", "dp",
                   "-o", str(out)])
    assert "on StewartPneumaticTwoChamber.fmu to t = 0.3 s" in capsys.readouterr().out
    assert res["path"] == out and res["frames"] == 4               # t = 0, 0.1, 0.2, 0.3
    with Image.open(out) as im:
        assert im.n_frames == 4
    with pytest.raises(SystemExit):
        an.main(["--live", "--plant", "two", "--fmu", str(fmu_path), "-o", str(tmp_path / "x.gif")])


def _red_pixels(frame):
    """The pixels of CONTACT_RGB (pure red): brighter red than anything of the colour map
    (coolwarm's reddest is (180, 4, 38))."""
    rgb = np.asarray(frame.convert("RGB")).astype(int)
    return np.argwhere((rgb[..., 0] > 230) & (rgb[..., 1] < 60) & (rgb[..., 2] < 60))


def test_a_joint_on_its_stop_is_drawn_red(heave_gif, fmu_path, tmp_path):
    """Issue 28: a joint whose stop moment is > 0 (leg[2].M_A from 0.5 s, leg[5].M_B from 0.8 s,
    docs/model.md 6.1) is drawn as a red dot at its joint: no red before 0.5 s, red near the
    projection of leg 2's base joint from then on, and near leg 5's platform joint from 0.8 s."""
    _, df = heave_gif
    df = df.copy()
    for i in range(1, 7):
        df[f"leg[{i}].M_A"] = 0.0
        df[f"leg[{i}].M_B"] = 0.0
    df.loc[df["time"] >= 0.5, "leg[2].M_A"] = 150.0
    df.loc[df["time"] >= 0.8, "leg[5].M_B"] = 80.0
    res = an.animate(df, tmp_path / "stops.gif", fps=FPS, fmu=fmu_path, log=None)
    with Image.open(res["path"]) as im:
        frames = [f.copy() for f in ImageSequence.Iterator(im)]
    anim = an.Animator(df, an.default_geometry(fmu_path))
    try:
        for frame, j in zip(frames, anim.frame_indices(FPS)):
            red = _red_pixels(frame)
            t = anim.t[j]
            if t < 0.5 - 1e-9:
                assert len(red) == 0, t
                continue
            anim.draw(j)
            g = anim.scene.at(anim.pose[j])
            spots = [anim.project(anim.scene.a[1])] + ([anim.project(g["top"][4])] if t >= 0.8 - 1e-9 else [])
            for cx, cy in spots:   # a red dot (9 pt, about 10 px) within a few pixels of the joint
                near = red[(np.abs(red[:, 1] - cx) < 8) & (np.abs(red[:, 0] - cy) < 8)]
                assert len(near) > 10, (t, cx, cy, len(red))
            far = red[np.min([np.hypot(red[:, 1] - cx, red[:, 0] - cy) for cx, cy in spots], axis=0) > 12]
            assert len(far) == 0, (t, far[:5])     # no red elsewhere
    finally:
        anim.close()

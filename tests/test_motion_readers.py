"""MVNX and BVH readers on small files the tests write, malformed ones, and the real samples."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mcret.app.cli import main
from mcret.errors import InputError
from mcret.motion.bvh import read_bvh
from mcret.motion.mvnx import read_mvnx

MOCAP = Path(__file__).parents[2] / "shared" / "mocap"

BVH = """HIERARCHY
ROOT Hips
{
  OFFSET 0.0 0.0 0.0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Arm
  {
    OFFSET 10.0 0.0 0.0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Hand
    {
      OFFSET 0.0 -20.0 0.0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 0.0 -5.0 0.0
      }
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.02
0 90 0 0 0 0 0 0 0 0 0 0
5 90 0 0 0 0 90 0 0 0 0 0
"""


def _mvnx(frames: str, segments: tuple[str, ...] = ("Pelvis", "RightHand"), version: int = 4) -> str:
    point = "pos_b" if version == 4 else "pos_s"
    segs = "".join(f'<segment label="{n}" id="{i + 1}"><points><point label="p"><{point}>0 0 0</{point}>'
                   f"</point></points></segment>" for i, n in enumerate(segments))
    return (f'<?xml version="1.0"?><mvnx xmlns="http://www.xsens.com/mvn/mvnx" version="{version}">'
            f'<subject frameRate="100" segmentCount="{len(segments)}"><segments>{segs}</segments>'
            f"<frames>{frames}</frames></subject></mvnx>")


def _frame(index: int, time_ms: float, hand: tuple[float, float, float], kind: str = "normal") -> str:
    return (f'<frame time="{time_ms}" index="{index}" type="{kind}"><orientation>1 0 0 0 0.7071068 0 0 0.7071068'
            f"</orientation><position>0 0 1 {hand[0]} {hand[1]} {hand[2]}</position>"
            f"<footContacts>1 1 0 0</footContacts></frame>")


def test_bvh_forward_kinematics_by_hand(tmp_path: Path) -> None:
    path = tmp_path / "arm.bvh"
    path.write_text(BVH)
    m = read_bvh(path, units="cm", up="y")
    assert m.segments == ["Hips", "Arm", "Hand"] and m.rate == pytest.approx(50.0)
    # frame 0 (Y up, cm): Hips at (0, 0.9, 0), Arm at (0.1, 0.9, 0), Hand at (0.1, 0.7, 0) → Z up: (z, x, y)
    np.testing.assert_allclose(m.positions[0], [[0, 0, 0.9], [0, 0.1, 0.9], [0, 0.1, 0.7]], atol=1e-12)
    # frame 1: root moved +5 cm in x; the arm turned 90° about Z (file axes): the hand swings to +x
    np.testing.assert_allclose(m.positions[1, 2], [0.0, 0.05 + 0.1 + 0.2, 0.9], atol=1e-12)
    R = pin.Quaternion(*m.orientations[1, 1]).toRotationMatrix()  # w, x, y, z order
    C = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(R, C @ pin.exp3(np.array([0, 0, np.pi / 2])) @ C.T, atol=1e-12)
    skipped = read_bvh(path, units="cm", up="y", skip_first=True)
    assert skipped.times.size == 1


def test_mvnx_normal_frames_only_and_sampling(tmp_path: Path) -> None:
    frames = (_frame(0, 0, (0, 0, 0), kind="tpose") + _frame(0, 0, (0.1, 0.2, 0.3)) + _frame(1, 10, (0.3, 0.2, 0.1)))
    path = tmp_path / "m.mvnx"
    path.write_text(_mvnx(frames))
    m = read_mvnx(path)
    assert m.times.tolist() == [0.0, 0.01] and m.rate == 100.0
    assert m.foot_contacts is not None and m.foot_contacts.tolist()[0] == [1, 1, 0, 0]
    p, q = m.sample(0.005)
    np.testing.assert_allclose(p[m.index("RightHand")], [0.2, 0.2, 0.2])
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)
    v3 = tmp_path / "v3.mvnx"
    v3.write_text(_mvnx(_frame(0, 0, (0.1, 0.2, 0.3)), version=3))
    assert read_mvnx(v3).positions.shape == (1, 2, 3)
    with pytest.raises(InputError, match="closest valid names: RightHand"):
        m.index("RightHnd")


BAD_MVNX = {
    "truncated": (lambda: _mvnx(_frame(0, 0, (0, 0, 0)))[:-40], r":1:\d+: invalid MVNX \(XML\)"),
    "wrong_count": (lambda: _mvnx(_frame(0, 0, (0, 0, 0)).replace("0 0 1 ", "0 0 ")),
                    "frame 0: position has 5 values, expected 6"),
    "nan": (lambda: _mvnx(_frame(0, 0, (float("nan"), 0, 0))), "frame 0: segment RightHand: position is not a finite"),
    "no_motion": (lambda: _mvnx(_frame(0, 0, (0, 0, 0), kind="tpose")), "no frame of type 'normal'"),
    "not_numbers": (lambda: _mvnx(_frame(0, 0, (0, 0, 0)).replace("0.7071068", "abc", 1)),
                    "frame 0: orientation: not a list of numbers"),
    "no_segments": (lambda: _mvnx(_frame(0, 0, (0, 0, 0)), segments=()), "no <segment>"),
    "time_backwards": (lambda: _mvnx(_frame(0, 10, (0, 0, 0)) + _frame(1, 5, (0, 0, 0))),
                       "frame 1: time does not increase"),
    "bad_rate": (lambda: _mvnx(_frame(0, 0, (0, 0, 0))).replace('frameRate="100"', 'frameRate="fast"'),
                 "frameRate> must be a positive number, got 'fast'"),
    "zero_quaternion": (lambda: _mvnx(_frame(0, 0, (0, 0, 0)).replace("1 0 0 0 0.7071068", "0 0 0 0 0.7071068")),
                        "frame 0: segment Pelvis: zero quaternion"),
}
BAD_BVH = {
    "channel_count": (lambda: BVH.replace("0 90 0 0 0 0 0 0 0 0 0 0", "0 90 0 0 0 0 0 0 0 0 0"),
                      ":24: frame 0: 11 values, expected 12"),
    "nan": (lambda: BVH.replace("5 90 0", "nan 90 0"), ":25: frame 1: NaN"),
    "unknown_channel": (lambda: BVH.replace("Zrotation Xrotation Yrotation\n    JOINT Hand",
                                            "Qrotation Xrotation Yrotation\n    JOINT Hand"),
                        ":9: joint Arm: unknown channel 'Qrotation'"),
    "frames_mismatch": (lambda: BVH.replace("Frames: 2", "Frames: 3"), "'Frames: 3' but 2 frame lines follow"),
    "truncated_hierarchy": (lambda: BVH.split("JOINT Hand")[0], "no MOTION section"),
    "zero_frames": (lambda: BVH.replace("Frames: 2", "Frames: 0").split("0 90 0")[0], "has no frames"),
    "zero_frame_time": (lambda: BVH.replace("Frame Time: 0.02", "Frame Time: 0"), ":23: Frame Time must be > 0"),
    "bad_offset": (lambda: BVH.replace("OFFSET 10.0 0.0 0.0", "OFFSET 10.0 zero 0.0"),
                   ":8: OFFSET y: expected a number, got 'zero'"),
}


BAD_FILES = {**{f"{k}.mvnx": v for k, v in BAD_MVNX.items()}, **{f"{k}.bvh": v for k, v in BAD_BVH.items()}}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_malformed_motion_file_exits_2_with_its_message(tmp_path: Path, name: str,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    """``mcret motion info`` on each broken file: exit 2 and a message naming the file and what is wrong."""
    make, message = BAD_FILES[name]
    path = tmp_path / name
    path.write_text(make())
    assert main(["motion", "info", str(path)]) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert str(path) in err
    assert "Traceback" not in err
    with pytest.raises(InputError, match=message):  # the readers raise the same error for library users
        (read_mvnx if name.endswith(".mvnx") else read_bvh)(path)


def test_unknown_motion_format_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "walk.c3d"
    path.write_text("not a motion")
    assert main(["motion", "info", str(path)]) == 2
    assert "unknown motion format '.c3d'; expected .mvnx or .bvh" in capsys.readouterr().err


@pytest.mark.skipif(not MOCAP.is_dir(), reason="the real samples in shared/mocap are not here")
def test_real_samples_read_and_agree() -> None:
    v4 = read_mvnx(MOCAP / "mpiea_india2018_upperbody_60hz.mvnx")
    assert (v4.times.size, v4.rate, len(v4.segments)) == (112, 60.0, 23)
    v3 = read_mvnx(MOCAP / "iit_Meri-020_mvnx_v3_240hz.mvnx")
    assert (v3.times.size, v3.rate) == (4, 240.0)
    bvh = read_bvh(MOCAP / "mpiea_india2018_upperbody_60hz.bvh", units="cm", up="y", skip_first=True)
    assert len(bvh.segments) == 23 and bvh.rate == pytest.approx(60.0, rel=1e-4)  # "Frame Time: 0.016667"
    # the same take exported twice: the right wrist joint (BVH) and the right hand origin (MVNX) agree
    np.testing.assert_allclose(bvh.positions[0, bvh.index("RightWrist")], v4.positions[0, v4.index("RightHand")],
                               atol=0.01)


def test_motion_cli_info_and_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import csv
    import json

    from mcret.app.cli import main

    path = tmp_path / "arm.bvh"
    path.write_text(BVH)
    assert main(["motion", "info", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["frames"] == 2 and info["segments"] == ["Hips", "Arm", "Hand"] and info["root_moves"]
    out = tmp_path / "arm.csv"
    assert main(["motion", "export", str(path), "--csv", str(out)]) == 0
    rows = list(csv.reader(out.open()))
    assert rows[0][:4] == ["time", "Hips_x", "Hips_y", "Hips_z"] and len(rows) == 3
    assert [float(v) for v in rows[1][1:4]] == pytest.approx([0.0, 0.0, 0.9])
    bad = tmp_path / "arm.txt"
    bad.write_text("x")
    assert main(["motion", "info", str(bad)]) == 2
    assert "unknown motion format" in capsys.readouterr().err

"""chromaseg.gnss: camera models, satellites (NMEA, RINEX), visibility, command.

References: hand-computed projections, OpenCV's cv2.fisheye, a numpy
transcription of OCamCalib's world2cam and of Suzuki's proj_fisheye.m,
pynmeagps (independent NMEA parser), Google's GSDC 2023 azimuth / elevation
table, gnss_lib_py's broadcast orbits (tests/data/gnss/glp_reference.csv) and
the consistency of consecutive broadcast ephemerides.
"""

from __future__ import annotations

import csv
import doctest
import importlib
import math
from functools import reduce
from pathlib import Path

import numpy as np
import pytest

import chromaseg
from chromaseg import gnss
from chromaseg.errors import DecodeError, InvalidDtypeError, InvalidInputError
from chromaseg.gnss import orbits

DATA = Path(__file__).parent / "data" / "gnss"


def nmea(body: str) -> str:
    """A sentence with its checksum (XOR of the body), computed here."""
    return f"${body}*{reduce(lambda a, c: a ^ c, body.encode(), 0):02X}"


# ------------------------------------------------------------------------------------------------ camera

def test_equidistant_hand_pixels_and_mirror() -> None:
    # f = 90 px / (pi / 2); (az, el) = (90, 45): theta = 45 deg -> r = 45 px
    cam = gnss.RadialCamera.from_lens_circle(100.0, 100.0, 90.0, width=201, height=201, mirror=True)
    p = cam.project([0.0, 90.0, 180.0, 270.0], [45.0] * 4)
    # mirror (camera view from below): north up, east LEFT, south down, west right
    np.testing.assert_allclose(p.x, [100, 55, 100, 145], atol=1e-9)
    np.testing.assert_allclose(p.y, [55, 100, 145, 100], atol=1e-9)
    q = cam.oriented(mirror=False).project([90.0], [45.0])  # sky-plot view: east right
    np.testing.assert_allclose([q.x[0], q.y[0]], [145, 100], atol=1e-9)


def test_heading_puts_that_azimuth_at_the_top() -> None:
    cam = gnss.RadialCamera.from_lens_circle(100.0, 100.0, 90.0, width=201, height=201, heading=30.0)
    p = cam.project([30.0, 120.0], [0.0, 0.0])
    np.testing.assert_allclose([p.x[0], p.y[0]], [100, 10], atol=1e-9)   # heading at the top
    np.testing.assert_allclose([p.x[1], p.y[1]], [10, 100], atol=1e-9)   # heading + 90 on the left (mirror)


def test_pitch_and_roll_move_the_zenith() -> None:
    # pitch 10: the axis tilts towards the heading (north), so the zenith is 10 deg behind it (below the centre)
    cam = gnss.RadialCamera.from_lens_circle(100.0, 100.0, 90.0, width=201, height=201, pitch=10.0)
    p = cam.project([0.0], [90.0])
    np.testing.assert_allclose([p.x[0], p.y[0]], [100, 110], atol=1e-9)
    # roll 10: axis towards heading + 90 (east); the zenith moves to the west, image right when mirrored
    cam = gnss.RadialCamera.from_lens_circle(100.0, 100.0, 90.0, width=201, height=201, roll=10.0)
    p = cam.project([0.0], [90.0])
    np.testing.assert_allclose([p.x[0], p.y[0]], [110, 100], atol=1e-9)
    # the axis direction itself lands on the centre
    p = cam.project([90.0], [80.0])
    np.testing.assert_allclose([p.x[0], p.y[0]], [100, 100], atol=1e-9)


@pytest.mark.parametrize("model,g", [("equidistant", lambda t: t), ("equisolid", lambda t: 2 * math.sin(t / 2)),
                                     ("orthographic", math.sin), ("stereographic", lambda t: 2 * math.tan(t / 2))])
def test_radial_models_formulas(model: str, g) -> None:  # type: ignore[no-untyped-def]
    cam = gnss.RadialCamera(width=400, height=400, cx=200.0, cy=200.0, focal=100.0, model=model, fov=180.0,
                            mirror=False)
    for el in (80.0, 50.0, 20.0):
        p = cam.project([90.0], [el])
        assert p.x[0] == pytest.approx(200 + 100 * g(math.radians(90 - el)), abs=1e-9)
        assert p.y[0] == pytest.approx(200.0, abs=1e-9)


def _roundtrip(cam: gnss.FisheyeCamera, rng: np.random.Generator, max_theta: float) -> None:
    az = rng.uniform(0, 360, 2000)
    el = rng.uniform(90 - max_theta, 89.5, 2000)
    p = cam.project(az, el)
    assert p.inside.mean() > 0.9
    d = cam.unproject(p.x, p.y)
    m = p.inside
    assert d.valid[m].all()
    np.testing.assert_allclose(d.elevation[m], el[m], atol=1e-6)
    np.testing.assert_allclose(((d.azimuth - az + 180) % 360 - 180)[m], 0, atol=1e-5)


@pytest.mark.parametrize("model", gnss.RADIAL_MODELS)
def test_radial_roundtrip_with_orientation(model: str, rng: np.random.Generator) -> None:
    cam = gnss.RadialCamera.from_lens_circle(300.0, 290.0, 280.0, width=600, height=600, model=model,
                                             fov=170.0, heading=37.0, pitch=4.0, roll=-3.0)
    _roundtrip(cam, rng, 75.0)


def test_kannala_brandt_matches_opencv(rng: np.random.Generator) -> None:
    cv2 = pytest.importorskip("cv2")
    K = np.array([[300.0, 0.0, 640.0], [0.0, 302.0, 480.0], [0.0, 0.0, 1.0]])
    D = np.array([0.05, -0.01, 0.003, -0.0005])
    cam = gnss.KannalaBrandtCamera(width=1280, height=960, K=K, D=D, fov=180.0, mirror=True)
    az, el = rng.uniform(0, 360, 500), rng.uniform(5, 89, 500)
    p = cam.project(az, el)
    # the camera frame of an unrotated upward camera, mirror: X = -east, Y = -north, Z = up
    e, n, u = np.cos(np.radians(el)) * np.sin(np.radians(az)), np.cos(np.radians(el)) * np.cos(np.radians(az)), \
        np.sin(np.radians(el))
    obj = np.stack([-e, -n, u], axis=1).reshape(-1, 1, 3)
    ref, _ = cv2.fisheye.projectPoints(obj, np.zeros(3), np.zeros(3), K, D)
    np.testing.assert_allclose(p.x, ref[:, 0, 0], atol=1e-6)
    np.testing.assert_allclose(p.y, ref[:, 0, 1], atol=1e-6)
    und = cv2.fisheye.undistortPoints(np.stack([p.x, p.y], axis=1).reshape(-1, 1, 2), K, D)
    d = cam.unproject(p.x, p.y)
    # OpenCV's undistorted normalised coordinates are tan(theta) (ux, uy); its solver loses
    # accuracy near theta = 90 deg, so compare up to 75 deg
    th = np.radians(90 - d.elevation)
    low = th < np.radians(75)
    np.testing.assert_allclose(np.hypot(und[:, 0, 0], und[:, 0, 1])[low], np.tan(th)[low], rtol=1e-5)
    np.testing.assert_allclose(d.elevation, el, atol=1e-6)
    _roundtrip(cam, rng, 80.0)


def test_opencv_yaml_written_by_opencv(tmp_path: Path) -> None:
    cv2 = pytest.importorskip("cv2")
    K = np.array([[310.5, 0.0, 400.25], [0.0, 309.75, 300.5], [0.0, 0.0, 1.0]])
    D = np.array([[0.01], [-0.002], [0.0003], [-0.00004]])
    path = str(tmp_path / "cam.yaml")
    fs = cv2.FileStorage(path, cv2.FILE_STORAGE_WRITE)
    fs.write("image_width", 800)
    fs.write("image_height", 600)
    fs.write("K", K)
    fs.write("D", D)
    fs.release()
    cam = gnss.read_opencv_yaml(path, heading=10.0)
    assert (cam.width, cam.height, cam.heading) == (800, 600, 10.0)
    np.testing.assert_array_equal(cam.K, K)
    np.testing.assert_array_equal(cam.D, D.ravel())
    bad = tmp_path / "bad.yaml"
    bad.write_text("%YAML:1.0\n---\nK: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 2. ]\n")
    with pytest.raises(DecodeError, match="declares 3x3"):
        gnss.read_opencv_yaml(bad)


OCAM = """#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB)

5 -2.600000e+02 0.000000e+00 1.200000e-03 -1.000000e-06 2.000000e-09

#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB)

{inv}

#center: "row" and "column", starting from 0 (C convention)

380.250000 510.750000

#affine parameters "c", "d", "e"

1.000500 0.000200 0.000300

#image size: "height" and "width"

768 1024
"""


def _world2cam_c(p3: np.ndarray, invpol: np.ndarray, xc: float, yc: float, c: float, d: float, e: float):
    """ocam_functions.c world2cam, transcribed."""
    out = []
    for x, y, z in p3:
        norm = math.sqrt(x * x + y * y)
        theta = math.atan(z / norm)
        rho, t_i = invpol[0], 1.0
        for a in invpol[1:]:
            t_i *= theta
            rho += t_i * a
        xx, yy = x / norm * rho, y / norm * rho
        out.append((xx * c + yy * d + xc, xx * e + yy + yc))
    return np.array(out)


def test_ocamcalib_reader_and_world2cam(tmp_path: Path, rng: np.random.Generator) -> None:
    pol = np.array([-260.0, 0.0, 1.2e-3, -1.0e-6, 2.0e-9])
    # fit the inverse polynomial rho(t) as OCamCalib does (t = atan(z / rho) of the direct model)
    rho = np.linspace(0, 420, 400)
    t = np.arctan2(np.polynomial.polynomial.polyval(rho, pol), rho)
    inv = np.polynomial.polynomial.polyfit(t, rho, 12)
    path = tmp_path / "calib_results.txt"
    path.write_text(OCAM.format(inv=" ".join([str(inv.size)] + [repr(float(v)) for v in inv])))
    cam = gnss.read_ocamcalib(path, fov=180.0)
    assert (cam.width, cam.height, cam.xc, cam.yc) == (1024, 768, 380.25, 510.75)
    az, el = rng.uniform(0, 360, 300), rng.uniform(20, 89, 300)
    p = cam.project(az, el)
    ce = np.cos(np.radians(el))
    en = np.stack([ce * np.sin(np.radians(az)), ce * np.cos(np.radians(az)), np.sin(np.radians(el))], axis=1)
    # OCam frame of an unrotated, mirrored upward camera: x = rows = -north, y = cols = -east, z = -up
    p3 = np.stack([-en[:, 1], -en[:, 0], -en[:, 2]], axis=1)
    ref = _world2cam_c(p3, inv, 380.25, 510.75, 1.0005, 0.0002, 0.0003)
    np.testing.assert_allclose(p.y, ref[:, 0], atol=1e-9)
    np.testing.assert_allclose(p.x, ref[:, 1], atol=1e-9)
    d = cam.unproject(p.x, p.y)   # cam2world with the direct polynomial: consistent to the fit's accuracy
    np.testing.assert_allclose(d.elevation, el, atol=0.05)
    (tmp_path / "short.txt").write_text("3 1 2\n")
    with pytest.raises(DecodeError):
        gnss.read_ocamcalib(tmp_path / "short.txt")


@pytest.mark.realdata
def test_fishcam_xml_matches_proj_fisheye_m(shared_data: Path, rng: np.random.Generator) -> None:
    cam = gnss.read_fishcam_xml(shared_data / "gnss" / "taroz_ge_gnss_visibility" / "fishcam.xml")
    az, el = rng.uniform(0, 360, 500), rng.uniform(0, 90, 500)
    # proj_fisheye.m: r = polyval(polyfit(el, r, 1), el); mx = r cosd(-az+90) + xc; my = H - (r sind(-az+90) + yc)
    p = np.polyfit([90.0, 0.0], [0.0, 300.0], 1)
    r = np.polyval(p, el)
    mx = r * np.cos(np.radians(-az + 90)) + 300
    my = 600 - (r * np.sin(np.radians(-az + 90)) + 300)
    q = cam.project(az, el)
    np.testing.assert_allclose(q.x, mx, atol=1e-9)
    np.testing.assert_allclose(q.y, my, atol=1e-9)
    _roundtrip(cam.oriented(heading=20.0), rng, 85.0)


def test_camera_errors() -> None:
    with pytest.raises(InvalidInputError, match="model"):
        gnss.RadialCamera(width=10, height=10, model="pinhole")
    with pytest.raises(InvalidInputError, match="orthographic"):
        gnss.RadialCamera(width=10, height=10, model="orthographic", fov=190.0)
    with pytest.raises(InvalidInputError, match="width"):
        gnss.RadialCamera(width=True, height=10)
    with pytest.raises(InvalidInputError, match="heading"):
        gnss.RadialCamera(width=10, height=10, heading=float("nan"))
    with pytest.raises(InvalidInputError, match="mirror"):
        gnss.RadialCamera(width=10, height=10, mirror=1)  # type: ignore[arg-type]
    cam = gnss.RadialCamera(width=10, height=10, cx=5.0, cy=5.0, focal=3.0)
    with pytest.raises(InvalidInputError, match="azimuth"):
        cam.project([np.inf], [0.0])
    with pytest.raises(InvalidDtypeError, match="elevation"):
        cam.project([0.0], ["a"])
    with pytest.raises(InvalidInputError, match="roi"):
        gnss.RadialCamera.from_roi(np.zeros((5, 5), bool))


def test_outside_field_of_view_flagged() -> None:
    cam = gnss.RadialCamera.from_lens_circle(50.0, 50.0, 45.0, width=101, height=101, fov=120.0)
    p = cam.project([0.0, 0.0], [35.0, 25.0])    # theta 55 (in) and 65 (out of the 60 deg half-fov)
    assert p.inside.tolist() == [True, False]
    d = cam.unproject([50.0, 50.0], [50.0, 0.0])  # centre; beyond the circle
    assert d.valid.tolist() == [True, False]


# -------------------------------------------------------------------------------------------------- NMEA

LOG = [
    nmea("GNRMC,235959.00,A,3540.04,N,13947.50,E,0.0,,151021,,,A"),
    nmea("GPGSV,2,1,05,05,45,010,42,12,-03,200,,13,,,30,15,80,359,50,1"),
    nmea("GPGSV,2,2,05,33,20,150,35,1"),
    nmea("GLGSV,1,1,01,70,30,090,38"),
    nmea("XXGSV,1,1,01,70,30,090,38"),
    nmea("GAGSV,1,1,01,11,30,090,"),
    nmea("GBGSV,1,1,01,07,10,100,40"),
    nmea("GQGSV,1,1,01,02,70,005,44,1"),
    nmea("GNGSV,1,1,02,301,15,120,33,401,55,240,41"),
    nmea("GPGGA,000000.00,3540.04,N,13947.50,E,1,12,0.8,2.0,M,39.0,M,,"),   # next second, past midnight
    nmea("GPGSV,1,1,01,05,46,011,41").replace("*", "*0") [:-1],           # broken checksum digits
    "$GPGSV,1,1,01,05,46,011",                                            # truncated, no checksum
    nmea("GPGSV,1,1,01,05,46,011,41,1"),
    nmea("GPGSV,1,1,01,0x,46,011,41"),                                    # non-numeric field
]


@pytest.mark.parametrize("engine", ["builtin", "pynmeagps"])
def test_nmea_log(engine: str, tmp_path: Path) -> None:
    if engine == "pynmeagps":
        pytest.importorskip("pynmeagps")
    path = tmp_path / "log.nmea"
    path.write_text("\r\n".join(LOG) + "\r\n")
    out = gnss.read_nmea(path, engine=engine)
    s = out.satellites
    got = list(zip(s.ids.tolist(), s.elevation.tolist(), s.azimuth.tolist(), s.cn0.tolist(), s.signal.tolist(),
                   s.time.astype("datetime64[s]").astype(str).tolist()))
    t0, t1 = "2021-10-15T23:59:59", "2021-10-16T00:00:00"
    nan = 0.0                                         # empty C/N0 field: not measured
    expect = [("G05", 45.0, 10.0, 42.0, "1", t0), ("G12", -3.0, 200.0, nan, "1", t0),
              ("G15", 80.0, 359.0, 50.0, "1", t0), ("S20", 20.0, 150.0, 35.0, "1", t0),
              ("R06", 30.0, 90.0, 38.0, "", t0), ("E11", 30.0, 90.0, nan, "", t0),
              ("C07", 10.0, 100.0, 40.0, "", t0), ("J02", 70.0, 5.0, 44.0, "1", t0),
              ("E01", 15.0, 120.0, 33.0, "", t0), ("C01", 55.0, 240.0, 41.0, "", t0),
              ("G05", 46.0, 11.0, 41.0, "1", t1)]
    assert len(got) == len(expect)
    for g, e in zip(got, expect):
        assert g == e
    assert s.measured.tolist() == [e[3] > 0 for e in expect]
    assert out.n_lines == len(LOG)
    assert out.skipped["no_position"] == 1            # G13 without azimuth / elevation
    assert out.skipped["talker"] == 1                 # XX
    if engine == "builtin":
        assert out.skipped["checksum"] == 2
        assert out.skipped["malformed"] == 1


def test_nmea_builtin_agrees_with_pynmeagps_on_a_long_log(tmp_path: Path, rng: np.random.Generator) -> None:
    pytest.importorskip("pynmeagps")
    lines = []
    for k in range(120):
        hh, mm, ss = 10, k // 60, k % 60
        lines.append(nmea(f"GNRMC,{hh:02d}{mm:02d}{ss:02d}.00,A,3540.04,N,13947.50,E,0.0,,010124,,,A"))
        for talker, ids in (("GP", range(1, 11)), ("GL", range(65, 72)), ("GA", range(1, 9)), ("GB", range(1, 13))):
            ids = list(ids)
            nmsg = (len(ids) + 3) // 4
            for m in range(nmsg):
                f = []
                for sv in ids[4 * m:4 * m + 4]:
                    cn = "" if rng.random() < 0.1 else str(int(rng.integers(20, 50)))
                    f.append(f"{sv:02d},{int(rng.integers(-5, 90)):02d},{int(rng.integers(0, 360)):03d},{cn}")
                sent = nmea(f"{talker}GSV,{nmsg},{m + 1},{len(ids):02d}," + ",".join(f))
                if rng.random() < 0.02:
                    sent = sent[:-2] + "00"
                lines.append(sent)
    path = tmp_path / "long.nmea"
    path.write_text("\n".join(lines) + "\n")
    a = gnss.read_nmea(path).satellites
    b = gnss.read_nmea(path, engine="pynmeagps").satellites
    assert len(a) == len(b) > 3000
    for f in ("prn", "azimuth", "elevation", "time"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))
    np.testing.assert_array_equal(a.system, b.system)
    np.testing.assert_array_equal(a.cn0, b.cn0)


def test_nmea_without_date() -> None:
    text = nmea("GPGGA,120000.00,3540.04,N,13947.50,E,1,12,0.8,2.0,M,39.0,M,,") + "\n" + \
        nmea("GPGSV,1,1,01,05,45,010,42") + "\n"
    with pytest.raises(InvalidInputError, match="date"):
        gnss.parse_nmea(text)
    s = gnss.parse_nmea(text, date="2024-01-02").satellites
    assert str(s.time[0].astype("datetime64[s]")) == "2024-01-02T12:00:00"
    out = gnss.parse_nmea("garbage\n\x00\xff\n$GPGSV,,,\n", date="2024-01-02")
    assert len(out.satellites) == 0 and out.skipped["checksum"] == 3


def test_nmea_satellite_numbering() -> None:
    assert gnss.nmea_satellite("GP", 32) == ("G", 32)
    assert gnss.nmea_satellite("GP", 46) == ("S", 33)       # PRN 133
    assert gnss.nmea_satellite("GN", 193) == ("J", 1)
    assert gnss.nmea_satellite("BD", 14) == ("C", 14)
    assert gnss.nmea_satellite("GA", 0) is None


def test_satellites_table() -> None:
    s = gnss.Satellites.from_arrays(time=np.array(["2021-01-01T00:00:00"] * 3, "datetime64[s]"),
                                    system=["G", "G", "E"], prn=[5, 5, 3], azimuth=[10.0, 10.0, 370 - 360.0],
                                    elevation=[20.0, 20.0, 30.0], cn0=[30.0, 40.0, np.nan], signal=["1", "7", ""])
    assert s.cn0.tolist() == [30.0, 40.0, 0.0] and s.measured.tolist() == [True, True, False]   # NaN: not measured
    u = s.unique()
    assert u.ids.tolist() == ["E03", "G05"] and u.cn0[1] == 40.0
    for bad in ([30.0, 40.0, np.inf], [30.0, -1.0, 2.0], [1.0, 2.0]):
        with pytest.raises(InvalidInputError, match="cn0"):
            gnss.Satellites.from_arrays(time=np.datetime64("2021"), system=["G"] * 3, prn=[1, 2, 3],
                                        azimuth=[0.0] * 3, elevation=[1.0] * 3, cn0=bad)
    with pytest.raises(InvalidInputError, match="system"):
        gnss.Satellites.from_arrays(time=np.datetime64("2021"), system=["X"], prn=[1], azimuth=[0.0],
                                    elevation=[0.0])
    with pytest.raises(InvalidInputError, match="elevation"):
        gnss.Satellites.from_arrays(time=np.datetime64("2021"), system=["G"], prn=[1], azimuth=[0.0],
                                    elevation=[91.0])
    with pytest.raises(InvalidDtypeError, match="prn"):
        gnss.Satellites.from_arrays(time=np.datetime64("2021"), system=["G"], prn=[1.5], azimuth=[0.0],
                                    elevation=[1.0])


# -------------------------------------------------------------------------------------------------- RINEX

@pytest.mark.realdata
def test_azel_matches_gsdc_table(shared_data: Path) -> None:
    with open(shared_data / "gnss" / "gnss_lib_py_unit_test" / "gsdc2023_pixel7pro" / "device_gnss.csv") as f:
        rows = [r for r in csv.DictReader(f) if r["SvElevationDegrees"] and r["WlsPositionXEcefMeters"]]
    assert len(rows) > 100
    for r in rows:
        sat = [float(r[f"SvPosition{a}EcefMeters"]) for a in "XYZ"]
        rx = [float(r[f"WlsPosition{a}EcefMeters"]) for a in "XYZ"]
        ae = gnss.ecef_to_azel(sat, rx)
        assert ae.elevation[0] == pytest.approx(float(r["SvElevationDegrees"]), abs=1e-6)
        assert ((ae.azimuth[0] - float(r["SvAzimuthDegrees"]) + 180) % 360 - 180) == pytest.approx(0, abs=1e-6)


@pytest.mark.realdata
def test_orbits_match_gnss_lib_py(shared_data: Path) -> None:
    nav = gnss.read_rinex_nav(shared_data / "gnss" / "taroz_ge_gnss_visibility" / "static" / "rover.nav")
    with open(DATA / "glp_reference.csv") as f:
        ref = list(csv.DictReader(f))
    tol = {"gps": 0.01, "qzss": 0.1, "galileo": 1.0}   # gnss_lib_py uses GPS's mu for Galileo (0.4 m here)
    n = 0
    for r in ref:
        sp = gnss.satellite_positions(nav, np.datetime64(r["time_gpst"]), healthy_only=False)
        s, p, x = sp.system, sp.prn, sp.xyz
        g, prn = r["sv"].split(":")
        k = np.flatnonzero((s == {"gps": "G", "galileo": "E", "qzss": "J"}[g]) & (p == int(prn)))
        assert k.size == 1
        assert np.linalg.norm(x[k[0]] - [float(r[a]) for a in "xyz"]) < tol[g]
        n += 1
    assert n == 32


@pytest.mark.realdata
def test_consecutive_ephemerides_agree(shared_data: Path) -> None:
    """Two broadcast ephemerides of one satellite, fitted independently, give the
    same position half way between their reference times (BeiDou GEO included)."""
    nav = gnss.read_rinex_nav(shared_data / "gnss" / "gnss_lib_py_unit_test" / "rinex_nav" /
                              "BRDM00DLR_S_20230730000_01D_MN.rnx")
    checked = {"G": 0, "E": 0, "C": 0, "J": 0, "geo": 0, "R": 0}
    for sys_, d in nav.kepler.items():
        toe = orbits._toe_gps(d, sys_)
        for prn in np.unique(d["prn"]):
            idx = np.flatnonzero(d["prn"] == prn)
            idx = idx[np.argsort(toe[idx])]
            for a, b in zip(idx[:-1], idx[1:]):
                if not 0 < toe[b] - toe[a] <= 7200:
                    continue
                t = np.array([(toe[a] + toe[b]) / 2])
                pa = orbits._kepler_xyz({k: v[[a]] for k, v in d.items()}, sys_, t)
                pb = orbits._kepler_xyz({k: v[[b]] for k, v in d.items()}, sys_, t)
                assert np.linalg.norm(pa - pb) < 15.0, (sys_, prn)
                assert 2.0e7 < np.linalg.norm(pa) < 4.6e7   # up to QZSS's IGSO apogee
                checked[sys_] += 1
                if sys_ == "C" and prn in orbits.BDS_GEO:
                    checked["geo"] += 1
    g = nav.glonass
    for prn in np.unique(g["prn"]):
        idx = np.flatnonzero(g["prn"] == prn)
        idx = idx[np.argsort(g["toe_gps"][idx])]
        for a, b in zip(idx[:-1], idx[1:]):
            if not 0 < g["toe_gps"][b] - g["toe_gps"][a] <= 1800:
                continue
            pa = orbits._glonass_xyz({k: v[[a]] for k, v in g.items()}, g["toe_gps"][[b]])
            assert np.linalg.norm(pa[0] - g["pos"][b]) < 60.0, prn
            checked["R"] += 1
    assert all(v > 0 for v in checked.values()), checked


@pytest.mark.realdata
def test_beidou_geo_is_geostationary(shared_data: Path) -> None:
    nav = gnss.read_rinex_nav(shared_data / "gnss" / "taroz_ge_gnss_visibility" / "static" / "rover.nav")
    t0 = np.datetime64("2021-10-15T04:45:00")
    a = gnss.satellite_positions(nav, t0, systems="C")
    b = gnss.satellite_positions(nav, t0 + np.timedelta64(600, "s"), systems="C")
    p0, x0, x1 = a.prn, a.xyz, b.xyz
    assert (a.prn == b.prn).all()
    k = np.flatnonzero(p0 == 3)[0]
    assert np.linalg.norm(x0[k]) == pytest.approx(42164e3, rel=2e-3)
    # an inclined GEO moves ~0.1 km/s (46 km in 600 s here); without the GEO rotation it would be ~3 km/s
    assert np.linalg.norm(x1[k] - x0[k]) < 100e3
    lon = math.degrees(math.atan2(x0[k, 1], x0[k, 0]))
    assert lon == pytest.approx(110.5, abs=1.5)          # C03 stands at 110.5 E


@pytest.mark.realdata
def test_static_constellation(shared_data: Path) -> None:
    base = shared_data / "gnss" / "taroz_ge_gnss_visibility" / "static"
    nav = gnss.read_rinex_nav(base / "rover.nav")
    assert sorted(nav.systems) == ["C", "E", "G", "J", "R"]
    obs = gnss.read_rinex_obs(base / "rover.obs")
    assert len(np.unique(obs.time)) == 356
    first = obs.time == obs.time[0]
    got = dict(zip(np.char.add(obs.system[first], obs.prn[first].astype("U2")).tolist(), obs.cn0[first].tolist()))
    assert got["G28"] == 36.0 and got["G13"] == 48.0     # the file's first epoch, read by hand
    s = gnss.satellites_from_nav(nav, (35.667387, 139.791677, 2.0), obs.time[0], healthy_only=False)
    s = gnss.with_cn0(s, obs)
    seen = set(np.char.add(obs.system[first], np.char.zfill(obs.prn[first].astype("U2"), 2)).tolist())
    ids = set(s.ids.tolist())
    assert len(seen & ids) >= 0.9 * len(seen)
    assert (s.elevation[np.isin(s.ids, list(seen))] > -1).all()   # the tracked satellites are above the horizon
    assert s.measured.sum() >= 0.9 * len(seen & ids)


@pytest.mark.realdata
def test_rinex_version_errors(tmp_path: Path, shared_data: Path) -> None:
    with pytest.raises(DecodeError, match="RINEX 2.00"):
        gnss.read_rinex_nav(shared_data / "gnss" / "gnss_lib_py_unit_test" / "rinex_nav" / "brdc1180.21n")
    p = tmp_path / "v4.rnx"
    p.write_text("     4.01           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE\n")
    with pytest.raises(DecodeError, match="RINEX 4.01"):
        gnss.read_rinex_nav(p)
    with pytest.raises(DecodeError, match="RINEX 4.01"):
        gnss.read_rinex_obs(p)
    p.write_text("     3.04           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE\n"
                 "                                                            END OF HEADER\n"
                 "X01 2023 03 14 00 00 00 2.030883915722e-04-3.865352482535e-12 0.000000000000e+00\n")
    with pytest.raises(DecodeError, match="unknown system 'X'"):
        gnss.read_rinex_nav(p)
    nav = gnss.read_rinex_nav(shared_data / "gnss" / "taroz_ge_gnss_visibility" / "static" / "rover.nav")
    with pytest.raises(InvalidInputError, match="time"):
        gnss.satellite_positions(nav, "yesterday")
    with pytest.raises(InvalidInputError, match="systems"):
        gnss.satellite_positions(nav, "2021-10-15T04:45", systems="GX")


# --------------------------------------------------------------------------------------------- visibility

def _circle_camera(n: int = 801) -> gnss.RadialCamera:
    c = (n - 1) / 2
    return gnss.RadialCamera.from_lens_circle(c, c, c, width=n, height=n)


def test_classify_and_margin_on_a_wall() -> None:
    cam = _circle_camera()
    d = cam.pixel_directions()
    # a wall to the east (az 45..135) up to 40 deg; sky elsewhere
    sky = d.valid & ~((d.azimuth > 45) & (d.azimuth < 135) & (d.elevation < 40))
    sats = gnss.Satellites.from_arrays(time=np.datetime64("2021-01-01"), system=["G"] * 4, prn=[1, 2, 3, 4],
                                       azimuth=[90.0, 90.0, 270.0, 90.0], elevation=[20.0, 60.0, 50.0, -5.0])
    v = gnss.classify_satellites(sky, cam, sats)
    assert v.verdict.tolist() == ["NLOS", "LOS", "LOS", "outside"]
    assert v.margin[0] == pytest.approx(20.0, abs=0.5)     # to the wall's top at 40 deg
    assert v.margin[1] == pytest.approx(20.0, abs=0.5)
    assert v.margin[2] == pytest.approx(50.0, abs=0.5)     # to the horizon (the FOV edge)
    assert v.margin[3] == pytest.approx(5.0, abs=0.5)      # 5 deg below the FOV edge (the horizon)
    sk = gnss.skyline(sky, cam)
    assert sk.elevation.size == 360
    np.testing.assert_allclose(sk.elevation[60:121], 40.0, atol=0.6)
    np.testing.assert_allclose(sk.elevation[150:360], 0.0, atol=0.6)
    txt = gnss.format_skyline(sk).splitlines()
    assert len(txt) == 361 and txt[91].split()[0] == "90"


def test_sky_view_factor_analytic() -> None:
    cam = _circle_camera()
    d = cam.pixel_directions()
    e0 = 30.0
    sky = d.valid & (d.elevation >= e0)
    # cosine-weighted: 1 - sin^2 e0 = cos^2 e0; solid angle: 1 - sin e0
    assert gnss.sky_view_factor(sky, cam) == pytest.approx(math.cos(math.radians(e0)) ** 2, abs=0.01)
    assert gnss.sky_view_factor(sky, cam, weighting="solid_angle") == pytest.approx(0.5, abs=0.01)
    assert gnss.sky_view_factor(np.zeros(cam.shape, bool), cam) == 0.0


def test_visibility_errors() -> None:
    cam = _circle_camera(101)
    with pytest.raises(InvalidInputError, match=r"sky_mask: expected shape \(101, 101\)"):
        gnss.skyline(np.ones((100, 101), bool), cam)
    with pytest.raises(InvalidDtypeError, match="sky_mask"):
        gnss.classify_satellites(np.ones((101, 101)), cam, [[0.0, 10.0]])
    with pytest.raises(InvalidInputError, match="bins"):
        gnss.skyline(np.ones((101, 101), bool), cam, bins=2)
    with pytest.raises(InvalidInputError, match="grid samples"):
        gnss.skyline(np.ones((101, 101), bool), cam, bins=7200, step=0.01)
    with pytest.raises(InvalidInputError, match="weighting"):
        gnss.sky_view_factor(np.ones((101, 101), bool), cam, weighting="x")
    with pytest.raises(InvalidInputError, match="max_offset"):
        gnss.match_times(np.zeros(1, "datetime64[s]"), np.zeros(1, "datetime64[s]"), max_offset=-1.0)


def test_match_times() -> None:
    ep = np.array(["2021-01-01T00:00:00", "2021-01-01T00:00:02", "2021-01-01T00:00:01"], "datetime64[s]")
    fr = np.array(["2021-01-01T00:00:01.4", "2021-01-01T00:00:01.6", "2021-01-01T00:00:03.5",
                   "2020-12-31T23:59:59.9"], "datetime64[ms]")
    m = gnss.match_times(fr, ep, max_offset=0.5)
    assert m.index.tolist() == [2, 1, -1, 0]
    np.testing.assert_allclose(m.offset[[0, 1, 3]], [0.4, -0.4, -0.1], atol=1e-9)


def test_plots_draw_the_verdicts() -> None:
    from chromaseg.gnss.plot import VERDICT_COLORS, overlay, sky_plot

    cam = _circle_camera(201)
    d = cam.pixel_directions()
    sky = d.valid & (d.elevation >= 30)
    sats = gnss.Satellites.from_arrays(time=np.datetime64("2021-01-01"), system=["G", "G"], prn=[1, 2],
                                       azimuth=[0.0, 180.0], elevation=[60.0, 10.0])
    v = gnss.classify_satellites(sky, cam, sats)
    img = overlay(np.zeros((201, 201, 3), np.uint8), v, sky_mask=sky)
    for k, verdict in enumerate(["LOS", "NLOS"]):
        assert img[int(round(v.y[k])), int(round(v.x[k]))].tolist() == list(VERDICT_COLORS[verdict])
    sp = sky_plot(sats, v, skyline=gnss.skyline(sky, cam), size=201)
    # south satellite at el 10: r = 80/90 * 95 px below the centre
    assert sp[100 + round(80 / 90 * 95), 100].tolist() == list(VERDICT_COLORS["NLOS"])


# ---------------------------------------------------------------------------------------------- command

def test_command_end_to_end(tmp_path: Path) -> None:
    import argparse

    from chromaseg import io, sky
    from chromaseg.gnss import cli

    n = 121
    yy, xx = np.mgrid[0:n, 0:n]
    c = (n - 1) / 2
    lens = (xx - c) ** 2 + (yy - c) ** 2 <= c * c
    truth = lens & ((xx - c) ** 2 + (yy - c) ** 2 <= 30 ** 2)
    img = np.zeros((n, n, 3), np.uint8)
    img[lens] = (90, 80, 70)
    img[truth] = (120, 170, 250)
    clf = sky.SkyClassifier().fit([img, img], [truth, truth])
    clf.save(tmp_path / "sky.npz")
    io.imwrite(tmp_path / "f1.png", img)
    log = tmp_path / "log.nmea"
    log.write_text("\n".join([nmea("GPRMC,120000.00,A,3540.04,N,13947.50,E,0.0,,010124,,,A"),
                              nmea("GPGSV,1,1,02,05,80,010,42,12,10,200,30")]) + "\n")
    ap = argparse.ArgumentParser()
    cli.add_parser(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["gnss", "--images", str(tmp_path / "f1.png"), "--model", str(tmp_path / "sky.npz"),
                          "--nmea", str(log), "--time", "2024-01-01T12:00:00.2", "--output", str(tmp_path / "out")])
    assert args.func(args) == 0
    with open(tmp_path / "out" / "satellites.csv") as f:
        rows = list(csv.DictReader(f))
    assert [(r["satellite"], r["verdict"]) for r in rows] == [("G05", "LOS"), ("G12", "NLOS")]
    assert (tmp_path / "out" / "f1_skyline.txt").read_text().count("\n") == 361
    assert io.imread(tmp_path / "out" / "f1_gnss.png").shape == (n, n, 3)
    args = ap.parse_args(["gnss", "--images", str(tmp_path / "f1.png"), "--model", str(tmp_path / "sky.npz"),
                          "--nmea", str(log), "--output", str(tmp_path / "out2")])
    with pytest.raises(InvalidInputError, match="--time"):  # no way to date the frame: a clear error
        args.func(args)
    from chromaseg.cli import main

    assert main(["gnss", "--images", str(tmp_path / "f1.png"), "--model", str(tmp_path / "sky.npz"),
                 "--nmea", str(log), "--output", str(tmp_path / "out2")]) == 1   # one line, no traceback
    # The batch layer: a second run with --resume skips the frame and rewrites the same tables.
    before = (tmp_path / "out" / "satellites.csv").read_text()
    args = ap.parse_args(["gnss", "--images", str(tmp_path), "--model", str(tmp_path / "sky.npz"), "--nmea", str(log),
                          "--time", "2024-01-01T12:00:00.2", "--output", str(tmp_path / "out"), "--resume"])
    assert args.func(args) == 0
    assert (tmp_path / "out" / "satellites.csv").read_text() == before


def test_import_chromaseg_stays_numpy_only() -> None:
    import subprocess
    import sys

    code = "import sys, chromaseg, chromaseg.gnss; print(any(m.startswith('pynmeagps') for m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("module", ["chromaseg.gnss.camera", "chromaseg.gnss.satellites", "chromaseg.gnss.orbits",
                                    "chromaseg.gnss.rinex_obs",
                                    "chromaseg.gnss.visibility", "chromaseg.gnss.plot"])
def test_docstring_examples(module: str) -> None:
    res = doctest.testmod(importlib.import_module(module), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert res.attempted > 0 and res.failed == 0


def test_version_is_there() -> None:
    assert chromaseg.__version__


@pytest.mark.realdata
def test_pseudoranges_fit_the_broadcast_orbits(shared_data: Path) -> None:
    """The receiver's own code measurements (first epoch of the static file)
    agree with the geometric ranges to the computed satellites, once the
    satellite clocks and one receiver clock bias are removed: an independent
    check of every system: the Kepler ones, BeiDou GEO included (its -5 deg
    rotation moves the satellite by ~3400 km, the range by ~300 km), and
    GLONASS (a UTC / GPST mix-up would move it by ~70 km)."""
    base = shared_data / "gnss" / "taroz_ge_gnss_visibility" / "static"
    nav = gnss.read_rinex_nav(base / "rover.nav")
    lines = (base / "rover.obs").read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith(">"))
    t = np.datetime64("2021-10-15T04:43:55.001", "ns")
    rx = np.array([-3961834.7597, 3348984.6847, 3698304.9852])   # APPROX POSITION XYZ of the header
    pr = {ln[:3].replace(" ", "0"): float(ln[3:17]) for ln in lines[i + 1:i + 1 + int(lines[i][32:35])]
          if ln[0] in "GRECJ" and ln[3:17].strip()}
    resid = {}
    for sv, p in pr.items():
        sys_, prn = sv[0], int(sv[1:])
        tx = t - np.timedelta64(int(p / orbits.C_LIGHT * 1e9), "ns")
        tx_s = float((tx - orbits.GPS_EPOCH).astype(np.int64)) / 1e9
        if sys_ == "R":
            g = nav.glonass
            k = np.flatnonzero(g["prn"] == prn)
            if not k.size:
                continue
            k = k[0]
            clk = g["clock"][k] + g["gamma"][k] * (tx_s - g["toe_gps"][k])
        else:
            d = nav.kepler[sys_]
            k = np.flatnonzero(d["prn"] == prn)
            if not k.size:
                continue
            k = k[0]
            dt = tx_s - d["toc_gps"][k]
            clk = d["af0"][k] + d["af1"][k] * dt + d["af2"][k] * dt * dt
        sp = gnss.satellite_positions(nav, tx, systems=sys_, healthy_only=False)
        x = sp.xyz[np.flatnonzero(sp.prn == prn)[0]]
        tau = p / orbits.C_LIGHT
        w = orbits.OMEGA_E[sys_] * tau
        x = np.array([math.cos(w) * x[0] + math.sin(w) * x[1], -math.sin(w) * x[0] + math.cos(w) * x[1], x[2]])
        resid[sv] = p - np.linalg.norm(x - rx) + orbits.C_LIGHT * clk
    # GLONASS has its own receiver clock bias (inter-system and inter-frequency biases): its residuals
    # are compared among themselves
    glo = [v for s, v in resid.items() if s[0] == "R"]
    assert len(glo) >= 3
    assert max(glo) - min(glo) < 150.0, glo
    resid = {s: v for s, v in resid.items() if s[0] != "R"}
    bias = np.median([v for s, v in resid.items() if s[0] == "G"])
    geo = [s for s in resid if s[0] == "C" and int(s[1:]) in orbits.BDS_GEO]
    assert geo and len(resid) >= 15
    for sv, v in resid.items():
        assert abs(v - bias) < 150.0, (sv, v - bias)     # atmosphere, multipath and inter-system biases: tens of metres


def test_nmea_chunks_give_the_same_table(monkeypatch: pytest.MonkeyPatch, rng: np.random.Generator) -> None:
    from chromaseg.gnss import _nmea_fast

    lines = []
    for k in range(400):
        t = (86400 - 200 + k) % 86400          # crosses midnight; GGA only: the date comes from date=
        hh, mm, ss = t // 3600, (t // 60) % 60, t % 60
        lines.append(nmea(f"GPGGA,{hh:02d}{mm:02d}{ss:02d}.50,3540.04,N,13947.50,E,1,12,0.8,2.0,M,39.0,M,,"))
        for m in range(3):
            if k == 100 and m == 1:
                continue                          # an incomplete group
            f = ",".join(f"{4 * m + j + 1:02d},{int(rng.integers(0, 90)):02d},{int(rng.integers(0, 360)):03d},40"
                         for j in range(4))
            lines.append(nmea(f"GPGSV,3,{m + 1},12,{f}"))
    text = "\n".join(lines) + "\n"
    whole = gnss.parse_nmea(text, date="2024-02-28")
    monkeypatch.setattr(_nmea_fast, "CHUNK", 997)
    parts = gnss.parse_nmea(text, date="2024-02-28")
    for f in ("time", "system", "prn", "azimuth", "elevation", "cn0", "signal"):
        np.testing.assert_array_equal(getattr(whole.satellites, f), getattr(parts.satellites, f))
    assert whole.skipped == parts.skipped and whole.skipped["incomplete_group"] == 1
    times = whole.satellites.time.astype("datetime64[ms]").astype(str)
    assert times[0] == "2024-02-28T23:56:40.500" and times[-1] == "2024-02-29T00:03:19.500"


@pytest.mark.realdata
def test_command_with_rinex(tmp_path: Path, shared_data: Path) -> None:
    import argparse

    from chromaseg import io, sky
    from chromaseg.gnss import cli

    n = 121
    yy, xx = np.mgrid[0:n, 0:n]
    c = (n - 1) / 2
    lens = (xx - c) ** 2 + (yy - c) ** 2 <= c * c
    truth = lens & ((xx - c) ** 2 + (yy - c) ** 2 <= 30 ** 2)   # open above ~45 deg
    img = np.zeros((n, n, 3), np.uint8)
    img[lens] = (90, 80, 70)
    img[truth] = (120, 170, 250)
    sky.SkyClassifier().fit([img, img], [truth, truth]).save(tmp_path / "sky.npz")
    io.imwrite(tmp_path / "f.png", img)
    base = shared_data / "gnss" / "taroz_ge_gnss_visibility" / "static"
    ap = argparse.ArgumentParser()
    cli.add_parser(ap.add_subparsers(dest="command"))
    args = ap.parse_args(["gnss", "--images", str(tmp_path / "f.png"), "--model", str(tmp_path / "sky.npz"),
                          "--rinex-nav", str(base / "rover.nav"), "--position", "35.667387,139.791677,2.0",
                          "--rinex-obs", str(base / "rover.obs"), "--time", "2021-10-15T04:43:55.001",
                          "--output", str(tmp_path / "out")])
    assert args.func(args) == 0
    with open(tmp_path / "out" / "satellites.csv") as f:
        rows = {r["satellite"]: r for r in csv.DictReader(f)}
    assert float(rows["G13"]["cn0"]) == 48.0          # the observation file's first epoch
    for r in rows.values():
        el = float(r["elevation"])
        if el > 50:
            assert r["verdict"] == "LOS", r
        elif el < 40:
            assert r["verdict"] == "NLOS", r
    assert (tmp_path / "out" / "f_skyplot.png").exists()
    bad = ap.parse_args(["gnss", "--images", str(tmp_path / "f.png"), "--model", str(tmp_path / "sky.npz"),
                         "--rinex-nav", str(base / "rover.nav"), "--time", "2021-10-15T04:43:55",
                         "--output", str(tmp_path / "out3")])
    with pytest.raises(InvalidInputError, match="--position"):   # --position missing
        bad.func(bad)


def test_bad_satellite_input() -> None:
    cam = _circle_camera(101)
    with pytest.raises(InvalidDtypeError, match="satellites"):
        gnss.classify_satellites(np.ones((101, 101), bool), cam, [["a", "b"]])
    with pytest.raises(InvalidInputError, match="satellites"):
        gnss.classify_satellites(np.ones((101, 101), bool), cam, [1.0, 2.0, 3.0])


# ------------------------------------------------------------------------------------ hardening (fuzz)

READERS = [gnss.read_camera, gnss.read_fishcam_xml, gnss.read_nmea, gnss.read_ocamcalib, gnss.read_opencv_yaml,
           gnss.read_rinex_nav, gnss.read_rinex_obs]


@pytest.mark.parametrize("reader", READERS, ids=lambda f: f.__name__)
@pytest.mark.parametrize("path", [None, 1, 0.5, True, np.zeros((2, 2)), [1, 2], {}, object()],
                         ids=["None", "int", "float", "bool", "array", "list", "dict", "object"])
def test_readers_refuse_a_non_path(reader, path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidDtypeError, match="path: expected a str or os.PathLike"):
        reader(path)


@pytest.mark.parametrize("reader", READERS, ids=lambda f: f.__name__)
def test_readers_path_rules(reader, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidInputError, match="path: expected a non-empty file name"):
        reader("")
    with pytest.raises(InvalidInputError, match="path: expected a non-empty file name"):
        reader(b"\x00")
    missing = str(tmp_path / "missing.txt")
    with pytest.raises(InvalidInputError, match="cannot read"):
        reader(missing.encode())                       # bytes paths are decoded, then read


def test_opencv_yaml_non_finite_size_is_a_decode_error(tmp_path: Path) -> None:
    p = tmp_path / "cam.yaml"
    p.write_text("%YAML:1.0\nimage_width: 1e309\nimage_height: 10\nK: !!opencv-matrix\n   rows: 3\n   cols: 3\n"
                 "   data: [ 1., 0., 1., 0., 1., 1., 0., 0., 1. ]\nD: !!opencv-matrix\n   rows: 4\n   cols: 1\n"
                 "   data: [ 0., 0., 0., 0. ]\n")
    with pytest.raises(DecodeError, match="integer image_width"):
        gnss.read_opencv_yaml(p)


def _obs() -> gnss.Observations:
    t = np.datetime64("2021-10-15T04:43:55", "ns")
    return gnss.Observations(np.array([t, t]), np.array(["G", "C"]), np.array([28, 3]), np.array([36.0, 43.0]),
                             np.array(["S1C", "S1I"]), 3.02)


def _sats(n: int = 2) -> gnss.Satellites:
    return gnss.Satellites.from_arrays(time=np.datetime64("2021-10-15T04:43:55"), system=["G"] * n,
                                       prn=list(range(1, n + 1)), azimuth=[10.0] * n, elevation=[30.0] * n)


@pytest.mark.parametrize("bad", [None, 3, 0.5, "x", np.zeros((2, 3)), [1, 2]], ids=repr)
def test_wrong_objects_are_named(bad) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(InvalidInputError, match="observations: expected a Observations"):
        gnss.with_cn0(_sats(), bad)
    with pytest.raises(InvalidInputError, match="satellites: expected a Satellites"):
        gnss.with_cn0(bad, _obs())
    with pytest.raises(InvalidInputError, match="nav: expected a Ephemerides"):
        gnss.satellite_positions(bad, "2021-01-01")
    with pytest.raises(InvalidInputError, match="nav: expected a Ephemerides"):
        gnss.satellites_from_nav(bad, (35.0, 139.0, 0.0), "2021-01-01")
    with pytest.raises(InvalidInputError, match="sky: expected a Skyline"):
        gnss.format_skyline(bad)
    with pytest.raises(InvalidInputError, match="camera: expected a FisheyeCamera"):
        gnss.skyline(np.ones((3, 3), bool), bad)
    if not isinstance(bad, str):
        with pytest.raises(InvalidInputError, match="talker"):
            gnss.nmea_satellite(bad, 1)


def test_nmea_satellite_number_type() -> None:
    for bad in (1.5, None, True, np.zeros(2), "5"):
        with pytest.raises(InvalidInputError, match="number"):
            gnss.nmea_satellite("GP", bad)  # type: ignore[arg-type]
    assert gnss.nmea_satellite("GP", np.int64(5)) == ("G", 5)
    assert gnss.nmea_satellite("GP", 10**30) is None    # any int: numbers beyond the tables are unknown


def test_satellites_constructor_validates_its_columns() -> None:
    t = np.zeros(2, "datetime64[ns]")
    good = dict(time=t, system=np.array(["G", "E"]), prn=np.array([1, 2]), azimuth=np.array([1.0, 2.0]),
                elevation=np.array([3.0, 4.0]), cn0=np.array([np.nan, 40.0]))
    s = gnss.Satellites(**good)
    assert s.signal.tolist() == ["", ""] and s.prn.dtype == np.int64 and s.cn0.tolist() == [0.0, 40.0]
    for name, bad, err in [("time", None, InvalidInputError), ("prn", None, InvalidInputError),
                           ("prn", np.array([1.5, 2.0]), InvalidDtypeError), ("system", np.array([1.0, 2.0]),
                                                                              InvalidDtypeError),
                           ("azimuth", np.array([1.0]), InvalidInputError),
                           ("elevation", np.array([np.inf, 0.0]), InvalidInputError),
                           ("cn0", np.array([np.inf, 0.0]), InvalidInputError),
                           ("time", np.array(["x", "y"]), InvalidInputError),
                           ("azimuth", [[1.0, 2.0], [3.0]], InvalidInputError)]:
        with pytest.raises(err, match=name):
            gnss.Satellites(**dict(good, **{name: bad}))
    with pytest.raises(InvalidInputError, match="prn"):
        gnss.Satellites(**dict(good, prn=0.5))
    empty = gnss.Satellites(np.zeros(0), np.array([]), np.arange(0), np.zeros(0), np.zeros(0), np.zeros(0))
    assert len(empty) == 0 and empty.system.dtype.kind == "U"


def test_times_out_of_the_ns_range_are_refused() -> None:
    # datetime64("3000-01-01") as datetime64[ns] silently wraps round to 1830: refuse it
    with pytest.raises(InvalidInputError, match="time: times outside"):
        gnss.Satellites.from_arrays(time=np.datetime64("3000-01-01"), system=["G"], prn=[1], azimuth=[0.0],
                                    elevation=[10.0])
    with pytest.raises(InvalidInputError, match="frame_times: times outside"):
        gnss.match_times(np.array(["1500-01-01"], "datetime64[D]"), np.zeros(1, "datetime64[s]"))
    with pytest.raises(InvalidInputError, match="date"):
        gnss.parse_nmea("", date="3000-01-01")
    with pytest.raises(InvalidInputError, match="date"):
        gnss.parse_nmea("", date=1e300)
    with pytest.raises(InvalidInputError, match="epoch_times: NaT"):
        gnss.match_times(np.zeros(1, "datetime64[s]"), np.array(["NaT"], "datetime64[s]"))
    with pytest.raises(InvalidInputError, match="frame_times"):
        gnss.match_times(np.array([np.nan]), np.zeros(1))
    with pytest.raises(InvalidDtypeError, match="frame_times"):
        gnss.match_times(np.array([1 + 1j]), np.zeros(1))


def test_engine_choice() -> None:
    for bad in ("", "BUILTIN", None, 1):
        with pytest.raises(InvalidInputError, match="engine"):
            gnss.parse_nmea("", engine=bad)  # type: ignore[arg-type]


def test_shape_mismatches_are_named() -> None:
    rx = orbits.geodetic_to_ecef(0.0, 0.0, 0.0)
    for sat in (0.0, np.zeros((2, 2)), np.zeros((1, 1, 4)), np.zeros(4)):
        with pytest.raises(InvalidInputError, match="satellite: expected ECEF positions"):
            gnss.ecef_to_azel(sat, rx)
    for rec in (-1, np.zeros((1, 3)), [], np.zeros(4)):
        with pytest.raises(InvalidInputError, match="receiver"):
            gnss.ecef_to_azel(np.ones((2, 3)) * 7e6, rec)
    with pytest.raises(InvalidInputError, match="receiver: cannot be converted"):
        gnss.ecef_to_azel(np.ones((2, 3)) * 7e6, [[1, 2], [3]])
    with pytest.raises(InvalidInputError, match="receiver: expected an ECEF position on the Earth"):
        gnss.ecef_to_azel(np.ones((2, 3)) * 7e6, [1e9, 0.0, 0.0])
    # (3,) is one satellite; (0, 3) none
    assert gnss.ecef_to_azel([7e6, 0.0, 0.0], rx).elevation.tolist() == [90.0]
    assert gnss.ecef_to_azel(np.zeros((0, 3)), rx).azimuth.shape == (0,)
    with pytest.raises(InvalidInputError, match="do not broadcast"):
        gnss.geodetic_to_ecef(np.zeros(3), np.zeros((2, 2)), np.zeros(3))
    with pytest.raises(InvalidInputError, match="longitude: cannot be converted"):
        gnss.geodetic_to_ecef(np.zeros(3), [[1, 2], [3]], np.zeros(3))
    with pytest.raises(InvalidInputError, match="height"):
        gnss.geodetic_to_ecef(0.0, 0.0, 1e300)
    cam = _circle_camera(11)
    with pytest.raises(InvalidInputError, match="sky_mask: cannot be converted"):
        gnss.skyline([[1, 2], [3]], cam)
    with pytest.raises(InvalidInputError, match="sky_mask: expected a bool mask"):
        gnss.sky_view_factor(None, cam)
    with pytest.raises(InvalidInputError, match="sky_mask"):
        gnss.classify_satellites([[True] * 11] * 10 + [[True] * 3], cam, [[0.0, 10.0]])
    with pytest.raises(InvalidInputError, match="azimuth, elevation"):
        cam.project(np.zeros(3), np.zeros(2))


def test_margins_are_finite_and_outside_ones_measure_the_edge() -> None:
    # all sky within the view: the only boundary is the FOV edge at the horizon (fov 180), so the margin of a
    # satellite at elevation e is |e| whether it is inside (LOS) or below the horizon ("outside")
    cam = _circle_camera(401)
    sky = cam.fov_mask()
    el = np.array([60.0, 20.0, -5.0, -30.0, -89.0])
    az = np.array([10.0, 100.0, 200.0, 300.0, 45.0])
    for bins, step, tol in [(360, 0.5, 0.6), (90, 3.0, 4.0), (4, 5.0, 46.0)]:
        v = gnss.classify_satellites(sky, cam, np.stack([az, el], axis=1), bins=bins, step=step)
        assert v.verdict.tolist() == ["LOS", "LOS", "outside", "outside", "outside"]
        assert np.isfinite(v.margin).all() and np.isfinite(v.x).all() and np.isfinite(v.y).all()
        np.testing.assert_allclose(v.margin, np.abs(el), atol=tol)
    # nothing observed: no boundary on the grid, margin 180 (the largest angle), never NaN
    tiny = gnss.RadialCamera(1, 1, cx=5.0, cy=5.0, focal=1.0)
    v = gnss.classify_satellites(np.ones((1, 1), bool), tiny, [[0.0, 90.0]])
    assert v.verdict.tolist() == ["outside"] and v.margin.tolist() == [180.0]


def test_grid_size_follows_the_image() -> None:
    small, big = _circle_camera(11), _circle_camera(301)
    ok = np.ones((11, 11), bool)
    # max(360 * 720, min(4e6, 4 * 121)) = 259200 samples for an 11 x 11 image
    assert gnss.skyline(ok, small, bins=720, step=0.5).elevation.shape == (720,)     # 720 * 360 = 259200
    with pytest.raises(InvalidInputError, match="259200 grid samples accepted for a 11x11 image"):
        gnss.skyline(ok, small, bins=721, step=0.5)
    with pytest.raises(InvalidInputError, match="grid samples"):
        gnss.sky_view_factor(ok, small, bins=360, step=0.1)                          # 360 * 1800
    # 301 x 301: 4 * 90601 = 362404 samples
    assert gnss.skyline(np.ones((301, 301), bool), big, bins=1000, step=0.5).elevation.shape == (1000,)  # 360000
    with pytest.raises(InvalidInputError, match="362404 grid samples"):
        gnss.skyline(np.ones((301, 301), bool), big, bins=1007, step=0.5)                               # 362520
    for bad in (0.0, -1.0, float("nan"), float("inf"), 5.5, True, "1", None):
        with pytest.raises(InvalidInputError, match="step"):
            gnss.skyline(ok, small, step=bad)
    for bad in (3, 7201, 4.0, True, None):
        with pytest.raises(InvalidInputError, match="bins"):
            gnss.skyline(ok, small, bins=bad)


def test_match_times_exact_nanoseconds_and_no_nan() -> None:
    t0 = np.datetime64("2021-01-01T00:00:00", "ns")
    ep = np.array([t0, t0 + np.timedelta64(2, "s")])
    fr = np.array([t0, t0 + np.timedelta64(1, "ns"), t0 + np.timedelta64(1, "s")])
    m = gnss.match_times(fr, ep, max_offset=1e-300)      # rounds to 0 ns: equal times only
    assert m.index.tolist() == [0, -1, -1] and m.offset.tolist() == [0.0, 0.0, 0.0]
    assert m.matched.tolist() == [True, False, False]
    m = gnss.match_times(fr, ep, max_offset=1e-9)       # one nanosecond
    assert m.index.tolist() == [0, 0, -1] and m.offset.tolist() == [0.0, 1e-9, 0.0]
    m = gnss.match_times(fr, ep, max_offset=1.0)        # the 1 s frame is a tie: the earlier epoch
    assert m.index.tolist() == [0, 0, 0] and m.offset.tolist() == [0.0, 1e-9, 1.0]
    # the extremes of datetime64[ns] (a span of 584 years, beyond int64 differences): no overflow
    far = np.array(["1678-01-01T00:00:00", "2262-01-01T00:00:00"], "datetime64[s]")
    m = gnss.match_times(np.array(["2261-12-31T23:59:59.75"], "datetime64[ms]"), far, max_offset=0.5)
    assert m.index.tolist() == [1] and m.offset.tolist() == [-0.25]
    m = gnss.match_times(np.array(["1678-01-01T00:00:00.5"], "datetime64[ms]"), far[::-1], max_offset=86400)
    assert m.index.tolist() == [1] and m.offset.tolist() == [0.5]
    # numbers are nanoseconds since 1970
    m = gnss.match_times([1.5e9, 7e9], [0, 2_000_000_000], max_offset=0.5)
    assert m.index.tolist() == [1, -1] and m.offset.tolist() == [-0.5, 0.0]
    for bad in (-1e-9, 86401.0, float("nan"), float("inf"), 1e300, True, None, "0.5"):
        with pytest.raises(InvalidInputError, match="max_offset"):
            gnss.match_times(fr, ep, max_offset=bad)
        with pytest.raises(InvalidInputError, match="max_offset"):
            gnss.with_cn0(_sats(), _obs(), max_offset=bad)


def test_with_cn0_nearest_in_integer_nanoseconds() -> None:
    obs = _obs()
    s = gnss.Satellites.from_arrays(time=np.datetime64("2021-10-15T04:43:55.000000001", "ns"), system=["G", "C"],
                                    prn=[28, 3], azimuth=[1.0, 2.0], elevation=[3.0, 4.0])
    assert gnss.with_cn0(s, obs, max_offset=0.0).cn0.tolist() == [0.0, 0.0]   # 1 ns off: no match at 0
    assert gnss.with_cn0(s, obs, max_offset=1e-9).cn0.tolist() == [36.0, 43.0]


ONE_GPS_NAV = (  # a synthetic GPS ephemeris (the fuzz suite's)
    "     3.04           N: GNSS NAV DATA    M: MIXED            RINEX VERSION / TYPE\n"
    "                                                            END OF HEADER\n"
    "G01 2022 01 01 00 00 00 1.234567890123E-04-1.136868377216E-12 0.000000000000E+00\n"
    "     1.000000000000E+01 2.000000000000E+01 4.000000000000E-09 1.000000000000E+00\n"
    "     1.000000000000E-06 5.000000000000E-03 8.000000000000E-06 5.153700000000E+03\n"
    "     5.184000000000E+05 1.000000000000E-08 2.000000000000E+00-1.000000000000E-08\n"
    "     9.600000000000E-01 2.000000000000E+02 1.000000000000E+00-8.000000000000E-09\n"
    "     1.000000000000E-10 1.000000000000E+00 2.190000000000E+03 0.000000000000E+00\n"
    "     2.000000000000E+00 0.000000000000E+00 1.000000000000E-09 1.000000000000E+01\n"
    "     5.184000000000E+05 4.000000000000E+00\n"
)


def test_satellite_positions_parameters(tmp_path: Path) -> None:
    f = tmp_path / "one.nav"
    f.write_text(ONE_GPS_NAV)
    nav = gnss.read_rinex_nav(f)
    t = "2022-01-01T00:00:00"
    assert len(gnss.satellite_positions(nav, t)) == 1
    for kw, name in [({"systems": 5}, "systems"), ({"systems": "G" * 65}, "systems"),
                     ({"healthy_only": 1}, "healthy_only"), ({"max_age": {"G": -1.0}}, "max_age"),
                     ({"max_age": {"X": 1.0}}, "max_age"), ({"max_age": [1]}, "max_age"),
                     ({"max_age": {"G": float("nan")}}, "max_age")]:
        with pytest.raises(InvalidInputError, match=name):
            gnss.satellite_positions(nav, t, **kw)
    for bad in (None, np.zeros(2, "datetime64[s]"), "x", 1e300):
        with pytest.raises((InvalidInputError, InvalidDtypeError), match="time"):
            gnss.satellite_positions(nav, bad)


def test_camera_methods_name_bad_arguments() -> None:
    cam = _circle_camera(11)
    with pytest.raises(InvalidInputError, match="x, y: shapes"):
        cam.unproject(np.zeros(0), np.zeros(3))
    with pytest.raises(InvalidInputError, match="model"):
        gnss.RadialCamera.from_lens_circle(5.0, 5.0, 5.0, width=11, height=11, model=np.array(["a", "b"]))
    with pytest.raises(InvalidInputError, match="model"):
        gnss.RadialCamera(11, 11, model=None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="roi: cannot be converted"):
        gnss.RadialCamera.from_roi([[1, 2], [3]])
    with pytest.raises(InvalidDtypeError, match="roi"):
        gnss.RadialCamera.from_roi(np.full((3, 3), np.nan))
    # an integer ROI (a 0 / 255 PNG) is a mask: columns 1..3, rows 0..2 -> centre (2, 1), radius (2 + 1) / 2 = 1.5,
    # f = 1.5 / (pi / 2) (equidistant, fov 180)
    roi = np.zeros((4, 5), np.uint8)
    roi[0:3, 1:4] = 255
    c = gnss.RadialCamera.from_roi(roi)
    assert (c.cx, c.cy, c.width, c.height) == (2.0, 1.0, 5, 4) and c.focal == pytest.approx(1.5 / (math.pi / 2))


def test_result_tables_and_plots_validate_their_inputs() -> None:
    from chromaseg.gnss.plot import overlay, sky_plot

    with pytest.raises(InvalidInputError, match="verdict"):
        gnss.Visibility(np.array(["LOS", "maybe"]), np.zeros(2), np.zeros(2), np.zeros(2))
    with pytest.raises(InvalidInputError, match="margin"):
        gnss.Visibility(np.array(["LOS"]), np.array([np.nan]), np.zeros(1), np.zeros(1))
    with pytest.raises(InvalidInputError, match="x: expected 1 values"):
        gnss.Visibility(np.array(["LOS"]), np.zeros(1), np.zeros(2), np.zeros(1))
    with pytest.raises(InvalidInputError, match="azimuth, elevation"):
        gnss.Skyline(np.zeros(0), np.zeros(0))
    v = gnss.Visibility(np.array(["LOS"]), np.zeros(1), np.array([5.0]), np.array([5.0]))
    img = np.zeros((11, 11, 3), np.uint8)
    with pytest.raises(InvalidInputError, match="visibility: expected a Visibility"):
        overlay(img, None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="sky_mask"):
        overlay(img, v, sky_mask=np.ones((3, 3), bool))
    with pytest.raises(InvalidDtypeError, match="image"):
        overlay(np.zeros((11, 11, 3), object), v)
    assert overlay(np.full((11, 11), 300, np.int64), v)[0, 0].tolist() == [255, 255, 255]   # clipped, not wrapped
    with pytest.raises(InvalidInputError, match="satellites: expected a Satellites"):
        sky_plot(None)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match="skyline: expected a Skyline"):
        sky_plot(_sats(), skyline=3)  # type: ignore[arg-type]


def test_satellites_select_and_at() -> None:
    s = _sats(3)
    assert s.select([True, False, True]).prn.tolist() == [1, 3]
    assert s.select([-1, 0]).prn.tolist() == [3, 1] and len(s.select([])) == 0
    assert s.at("2021-10-15T04:43:55").prn.tolist() == [1, 2, 3] and len(s.at("2021-10-15T04:43:56")) == 0
    for bad, err in [([True], InvalidInputError), ([3], InvalidInputError), ([-4], InvalidInputError),
                     ([0.5], InvalidDtypeError), ([[0]], InvalidInputError), ([[0], [1, 2]], InvalidInputError)]:
        with pytest.raises(err, match="keep"):
            s.select(bad)
    for bad in (None, "x", 1e300, ["2021-01-01", "2021-01-02"]):
        with pytest.raises((InvalidInputError, InvalidDtypeError), match="time"):
            s.at(bad)


def test_camera_parameters_bounded_so_projections_stay_finite() -> None:
    for kw in ({"cx": 1e300}, {"cy": -1e8}, {"focal": 1.8e308}, {"focal": 0.0}, {"cx": "1"}):
        with pytest.raises(InvalidInputError, match=next(iter(kw))):
            gnss.RadialCamera(10, 10, **kw)  # type: ignore[arg-type]
    K = np.array([[300.0, 0.0, 5.0], [0.0, 300.0, 5.0], [0.0, 0.0, 1.0]])
    with pytest.raises(InvalidDtypeError, match="D"):
        gnss.KannalaBrandtCamera(width=10, height=10, K=K, D="not an array")
    with pytest.raises(InvalidInputError, match="K"):
        gnss.KannalaBrandtCamera(width=10, height=10, K=K * 1e300, D=np.zeros(4))
    with pytest.raises(InvalidInputError, match="K"):
        gnss.KannalaBrandtCamera(width=10, height=10, K=K.ravel(), D=np.zeros(4))       # 9 values, not 3x3
    with pytest.raises(InvalidInputError, match="D"):
        gnss.KannalaBrandtCamera(width=10, height=10, K=K, D=[[0.0, 0.0], [0.0]])
    with pytest.raises(InvalidInputError, match="pol"):
        gnss.OCamCamera(width=10, height=10, pol=[-1e13, 0.0], invpol=[1.0, 2.0])
    with pytest.raises(InvalidInputError, match="coefficients"):
        gnss.PolynomialCamera(width=10, height=10, coefficients=[np.inf, 1.0])
    # at the bound: equidistant f = 1e7 px, the east horizon (theta = pi / 2) mirrored to the left: x = -f pi / 2
    cam = gnss.RadialCamera(10, 10, focal=1e7, cx=0.0, cy=0.0)
    p = cam.project([90.0, 0.0], [0.0, -89.0])
    assert p.x[0] == pytest.approx(-1e7 * math.pi / 2) and np.isfinite(p.x).all() and np.isfinite(p.y).all()
    v = gnss.classify_satellites(np.ones((10, 10), bool), cam, [[90.0, 0.0], [0.0, 90.0]])
    assert v.verdict.tolist() == ["outside", "LOS"] and np.isfinite(v.margin).all()

"""GNSS line of sight from an upward fisheye camera's sky mask.

Project each satellite into the frame with a fisheye camera model, read the
sky mask there and decide line of sight (LOS) or not (NLOS); compute the
skyline (elevation mask per azimuth) and the sky-view factor.

Modules
-------
camera
    Fisheye models (ideal radial mappings, OpenCV Kannala-Brandt,
    OCamCalib, polynomial tables) and their file readers.
satellites
    The :class:`Satellites` table and NMEA GSV reading.
orbits
    RINEX 3 navigation files: broadcast-ephemeris orbits (GPS, Galileo,
    BeiDou, QZSS, GLONASS), geodesy and azimuth / elevation.
rinex_obs
    RINEX 3 observation files: C/N0 per satellite and epoch.
visibility
    LOS / NLOS classification with margins, skyline, sky-view factor, and
    frame-to-epoch time matching.
plot
    Sky plots and frame overlays (numpy drawing).

Only numpy is needed; ``engine="pynmeagps"`` of :func:`read_nmea` needs the
``gnss`` extra.
"""

from __future__ import annotations

from .camera import (
    RADIAL_MODELS,
    Directions,
    FisheyeCamera,
    KannalaBrandtCamera,
    OCamCamera,
    Pixels,
    PolynomialCamera,
    RadialCamera,
    read_camera,
    read_fishcam_xml,
    read_ocamcalib,
    read_opencv_yaml,
)
from .orbits import (
    AzEl,
    Ephemerides,
    SatellitePositions,
    ecef_to_azel,
    geodetic_to_ecef,
    read_rinex_nav,
    satellite_positions,
    satellites_from_nav,
)
from .rinex_obs import Observations, read_rinex_obs, with_cn0
from .satellites import SYSTEMS, NmeaLog, Satellites, nmea_satellite, parse_nmea, read_nmea
from .visibility import (
    LOS,
    NLOS,
    OUTSIDE,
    Skyline,
    TimeMatch,
    Visibility,
    classify_satellites,
    format_skyline,
    match_times,
    sky_view_factor,
    skyline,
)

__all__ = [
    "RADIAL_MODELS",
    "Directions",
    "FisheyeCamera",
    "KannalaBrandtCamera",
    "OCamCamera",
    "Pixels",
    "PolynomialCamera",
    "RadialCamera",
    "read_camera",
    "read_fishcam_xml",
    "read_ocamcalib",
    "read_opencv_yaml",
    "SYSTEMS",
    "NmeaLog",
    "Satellites",
    "nmea_satellite",
    "parse_nmea",
    "read_nmea",
    "AzEl",
    "Ephemerides",
    "SatellitePositions",
    "ecef_to_azel",
    "geodetic_to_ecef",
    "read_rinex_nav",
    "satellite_positions",
    "satellites_from_nav",
    "Observations",
    "read_rinex_obs",
    "with_cn0",
    "LOS",
    "NLOS",
    "OUTSIDE",
    "Skyline",
    "TimeMatch",
    "Visibility",
    "classify_satellites",
    "format_skyline",
    "match_times",
    "sky_view_factor",
    "skyline",
]

"""Regenerate glp_reference.csv: satellite ECEF positions computed by gnss_lib_py
(an independent implementation) from the static RINEX navigation file of
taroz/ge-gnss-visibility. Needs gnss-lib-py (not a chromaseg dependency):

    python tests/data/gnss/make_glp_reference.py /path/to/shared/data/gnss
"""
import sys
from pathlib import Path

import numpy as np
import gnss_lib_py as glp
from gnss_lib_py.utils.sv_models import find_sv_states
from gnss_lib_py.utils.time_conversions import datetime_to_tow, gps_datetime_to_gps_millis
from datetime import datetime, timezone

root = Path(sys.argv[1])
nav = glp.RinexNav(str(root / "taroz_ge_gnss_visibility" / "static" / "rover.nav"))
out = ["time_gpst,sv,x,y,z"]
for t in ["2021-10-15T04:45:00", "2021-10-15T04:49:30"]:
    dt = datetime.fromisoformat(t).replace(tzinfo=timezone.utc)
    ms = gps_datetime_to_gps_millis(dt)
    for gid in ("gps", "galileo", "qzss"):
        eph = nav.where("gnss_id", gid)
        if eph.shape[1] == 0:
            continue
        st = find_sv_states(ms, eph)
        for k in range(st.shape[1]):
            sv = st["gnss_sv_id", k] if "gnss_sv_id" in st.rows else f"{gid}{st['sv_id', k]}"
            x, y, z = (float(st[f"{a}_sv_m", k]) for a in "xyz")
            out.append(f"{t},{gid}:{int(st['sv_id', k])},{x:.4f},{y:.4f},{z:.4f}")
(Path(__file__).parent / "glp_reference.csv").write_text("\n".join(out) + "\n")
print(len(out) - 1, "rows")

"""chromaseg's vectorised NMEA 0183 reader (private; see satellites.read_nmea).

Everything is done on the file's bytes with numpy: line and field
boundaries from the positions of ``\\n``, ``,`` and ``*``; checksums from one
running XOR; numbers parsed from gathered byte windows. Python-level work
is per distinct (talker, satellite number) pair, not per sentence.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

#: Widest numeric field parsed (bytes); longer fields are malformed.
WIDTH = 10
#: Most satellites per GSV sentence accepted (NMEA: 4).
MAX_GROUPS = 8


def _code(s: bytes) -> int:
    return (s[0] << 16) | (s[1] << 8) | s[2]


def _hexval(b: np.ndarray) -> np.ndarray:
    v = np.full(b.shape, 255, np.int32)
    d = (b >= 48) & (b <= 57)
    v[d] = b[d] - 48
    u = (b >= 65) & (b <= 70)
    v[u] = b[u] - 55
    lo = (b >= 97) & (b <= 102)
    v[lo] = b[lo] - 87
    return v


def numbers(buf: np.ndarray, fs: np.ndarray, fe: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Decimal fields buf[fs:fe] -> (value, empty, bad); '-' sign and one '.' allowed.

    Fields of up to three digits (nearly all of NMEA's) take a fast path;
    the others go through :func:`_numbers_general`."""
    lens = fe - fs
    top = max(buf.size - 1, 0)
    d0 = buf[np.minimum(fs, top)].astype(np.int16) - 48
    d1 = buf[np.minimum(fs + 1, top)].astype(np.int16) - 48
    d2 = buf[np.minimum(fs + 2, top)].astype(np.int16) - 48
    ok0, ok1, ok2 = (d0 >= 0) & (d0 <= 9), (d1 >= 0) & (d1 <= 9), (d2 >= 0) & (d2 <= 9)
    l1, l2, l3 = lens == 1, lens == 2, lens == 3
    fast = (l1 & ok0) | (l2 & ok0 & ok1) | (l3 & ok0 & ok1 & ok2)
    val = np.where(l1, d0, np.where(l2, d0 * 10 + d1, d0 * 100 + d1 * 10 + d2)).astype(np.float64)
    empty = lens <= 0
    bad = np.zeros(fs.size, bool)
    slow = np.flatnonzero(~fast & ~empty)
    if slow.size:
        v, _, b = _numbers_general(buf, fs[slow], fe[slow])
        val[slow], bad[slow] = v, b
    val[empty] = 0.0
    return val, empty, bad


def _at_boundaries(buf: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Value of the field between separators q and p (exclusive) for fields of
    up to three digits with an optional '-': (value int16, empty, fast).

    ``p - 3`` may be negative (a separator at the very start of the chunk):
    it wraps, and such a field is never part of a valid sentence."""
    L = p - q - 1
    d1, d2, d3 = (buf.take(p - k) - np.uint8(48) for k in (1, 2, 3))   # uint8: non-digits wrap above 9
    i1, i2, i3 = d1 <= 9, d2 <= 9, d3 <= 9
    neg = buf.take(q + 1) == 45
    neg &= L >= 2
    nd = L - neg
    fast = ((nd == 1) & i1) | ((nd == 2) & i1 & i2) | ((nd == 3) & i1 & i2 & i3)
    v = d1.astype(np.int16)
    v += np.where(nd >= 2, d2 * np.int16(10), np.int16(0))
    v += np.where(nd >= 3, d3 * np.int16(100), np.int16(0))
    np.negative(v, out=v, where=neg)
    return v, L <= 0, fast


def _numbers_general(buf: np.ndarray, fs: np.ndarray, fe: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    n = fs.size
    lens = fe - fs
    pos = np.arange(WIDTH)
    inb = pos < lens[:, None]
    if buf.size:
        b = np.where(inb, buf[np.minimum(fs[:, None] + pos, buf.size - 1)], 0).astype(np.int64)
    else:
        b = np.zeros((n, WIDTH), np.int64)
    empty = lens <= 0
    neg = b[:, 0] == 45
    dot = b == 46
    digit = (b >= 48) & (b <= 57)
    sign_ok = (pos == 0) & neg[:, None]
    bad = ((~(digit | dot | sign_ok) & inb).any(axis=1) | (lens > WIDTH) | (dot.sum(axis=1) > 1)
           | (~empty & (digit.sum(axis=1) == 0)))
    has_dot = dot.any(axis=1)
    end = np.where(has_dot, dot.argmax(axis=1), lens)
    val = np.zeros(n)
    frac = np.zeros(n)
    scale = np.ones(n)
    for k in range(WIDTH):
        dk = digit[:, k]
        val = np.where(dk & (k < end), val * 10 + (b[:, k] - 48), val)
        fk = dk & (k > end) & has_dot
        scale = np.where(fk, scale / 10, scale)
        frac = np.where(fk, frac + (b[:, k] - 48) * scale, frac)
    val = val + frac
    return np.where(neg, -val, val), empty, bad


_TABLES: dict[tuple[str, Any], tuple[np.ndarray, np.ndarray]] = {}


def _talker_table(talker: str, satellite: Callable[[str, int], tuple[str, int] | None]) -> tuple[np.ndarray,
                                                                                                 np.ndarray]:
    """System letter and number of satellite IDs 0..999 under one talker (cached)."""
    key = (talker, satellite)
    t = _TABLES.get(key)
    if t is None:
        sys_ = np.full(1000, "", "U1")
        prn = np.zeros(1000, np.int64)
        for n in range(1, 1000):
            m = satellite(talker, n)
            if m is not None:
                sys_[n], prn[n] = m
        t = _TABLES[key] = (sys_, prn)
    return t


#: Bytes per chunk: the arrays of a chunk stay in cache and memory is bounded.
CHUNK = 1 << 21


def parse(raw: bytes, day0: np.datetime64 | None,
          satellite: Callable[[str, int], tuple[str, int] | None]) -> dict[str, Any]:
    """Columns of the GSV satellites of an NMEA byte string (see read_nmea),
    parsed in chunks of about CHUNK bytes cut at line ends."""
    carry: dict[str, Any] = {"day": day0, "tod": None, "epoch": None, "done": True, "explicit": day0 is not None}
    parts: list[dict[str, Any]] = []
    pos = 0
    n = len(raw)
    while pos < n:
        end = n if n - pos <= CHUNK else raw.find(b"\n", pos + CHUNK)
        end = n if end < 0 else end + 1
        try:
            parts.append(_parse_chunk(raw[pos:end], carry, satellite))
        except ValueError:
            if pos == 0 and end < n:      # no date in the first chunk: look at the whole log
                parts = [_parse_chunk(raw, carry, satellite)]
                end = n
            else:
                raise
        pos = end
    skipped = {k: sum(p["skipped"][k] for p in parts) for k in parts[0]["skipped"]} if parts else \
        {"checksum": 0, "malformed": 0, "talker": 0, "no_time": 0, "no_position": 0, "incomplete_group": 0}
    if not carry["done"]:
        skipped["incomplete_group"] += 1
    out: dict[str, Any] = {"n_lines": sum(p["n_lines"] for p in parts), "n_gsv": sum(p["n_gsv"] for p in parts),
                           "skipped": skipped}
    cols = [p for p in parts if "time" in p]
    if cols:
        for k in ("time", "system", "prn", "azimuth", "elevation", "cn0", "signal"):
            out[k] = np.concatenate([p[k] for p in cols])
    return out


def _parse_chunk(raw: bytes, carry: dict[str, Any],
                 satellite: Callable[[str, int], tuple[str, int] | None]) -> dict[str, Any]:
    """One chunk; ``carry`` passes the date, the last time and the group state on."""
    skipped = {"checksum": 0, "malformed": 0, "talker": 0, "no_time": 0, "no_position": 0, "incomplete_group": 0}
    buf = np.frombuffer(raw, np.uint8)
    nl = np.flatnonzero(buf == 10)
    starts = np.concatenate([[0], nl + 1]).astype(np.int64)
    ends = np.concatenate([nl, [buf.size]]).astype(np.int64)
    cr = (ends > starts) & (buf[np.clip(ends - 1, 0, max(buf.size - 1, 0))] == 13) if buf.size else ends > starts
    ends = ends - cr
    keep = ends > starts
    starts, ends = starts[keep], ends[keep]
    out: dict[str, Any] = {"n_lines": int(starts.size), "n_gsv": 0, "skipped": skipped}
    if buf.size < 8:                 # no room for "$ttGSV,*hh": every line is malformed
        skipped["checksum"] = int(starts.size)
        return out
    stars = np.flatnonzero(buf == 42)
    if stars.size:
        j = np.searchsorted(stars, starts)
        star = np.where(j < stars.size, stars[np.minimum(j, stars.size - 1)], -1)
    else:
        star = np.full(starts.size, -1, np.int64)
    shape_ok = (buf[starts] == 36) & (star > starts + 6) & (star < ends) & (ends - star >= 3)
    s_ok = np.where(shape_ok, star, np.minimum(starts + 2, buf.size))
    # XOR of each body [start + 1, star): reduceat over the interleaved segment bounds (the odd
    # segments, between a star and the next line, are dropped)
    seg = np.empty(2 * starts.size, np.int64)
    seg[0::2], seg[1::2] = starts + 1, s_ok
    calc = np.bitwise_xor.reduceat(np.append(buf, np.uint8(0)), seg)[0::2]
    h1 = _hexval(buf[np.minimum(s_ok + 1, buf.size - 1)])
    h2 = _hexval(buf[np.minimum(s_ok + 2, buf.size - 1)])
    high = np.flatnonzero(buf >= 128)            # non-ASCII bytes: their lines are not NMEA
    ascii_ok = np.ones(starts.size, bool)
    if high.size:
        ascii_ok = np.searchsorted(high, starts) == np.searchsorted(high, s_ok)
    good = shape_ok & ascii_ok & (h1 < 16) & (h2 < 16) & ((h1 * 16 + h2) == calc)
    skipped["checksum"] = int((~good).sum())
    st, sr = starts[good], star[good]
    code = (buf[st + 3].astype(np.int64) << 16) | (buf[st + 4].astype(np.int64) << 8) | buf[st + 5]
    commas = np.flatnonzero(buf == 44)
    c_lo = np.searchsorted(commas, st)
    c_hi = np.searchsorted(commas, sr)
    ncomma = c_hi - c_lo
    # the address field is "$ttsss" followed by a comma
    addr_ok = (ncomma > 0) & (commas[np.minimum(c_lo, max(commas.size - 1, 0))] == st + 6) if commas.size else \
        np.zeros(st.size, bool)

    def field(rows: np.ndarray, k: np.ndarray | int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Bounds of field k (1 = after the address) of the rows; has = it exists."""
        p = c_lo[rows] + k - 1
        has = p < c_hi[rows]
        cp = np.minimum(p, commas.size - 1)
        fs = commas[cp] + 1
        nxt = np.minimum(p + 1, commas.size - 1)
        fe = np.where(p + 1 < c_hi[rows], commas[nxt], sr[rows])
        return np.where(has, fs, 0), np.where(has, fe, 0), has

    # ---- times
    t_codes = [_code(b"RMC"), _code(b"GGA"), _code(b"GNS"), _code(b"ZDA"), _code(b"GLL")]
    trow = np.flatnonzero(np.isin(code, t_codes) & addr_ok)
    tcode = code[trow]
    kf = np.where(tcode == _code(b"GLL"), 5, 1)
    fs, fe, has = field(trow, kf)
    L = fe - fs
    pos6 = np.minimum(fs[:, None] + np.arange(6), buf.size - 1)
    d6 = buf[pos6].astype(np.int64) - 48
    digits_ok = has & (L >= 6) & ((d6 >= 0) & (d6 <= 9)).all(axis=1)
    hh, mm = d6[:, 0] * 10 + d6[:, 1], d6[:, 2] * 10 + d6[:, 3]
    sec_i = d6[:, 4] * 10 + d6[:, 5]
    fv, fempty, fbad = numbers(buf, fs + 6, np.maximum(fe, fs + 6))
    tod_ok = digits_ok & (hh < 24) & (mm < 60) & (sec_i < 61) & (fempty | ~fbad) & (fv >= 0) & (fv < 1)
    tod = hh * 3600 + mm * 60 + sec_i + np.where(fempty, 0.0, fv)
    # dates: RMC field 9 (ddmmyy), ZDA fields 2, 3, 4
    is_rmc, is_zda = tcode == _code(b"RMC"), tcode == _code(b"ZDA")
    y = np.zeros(trow.size, np.int64)
    mo = np.zeros(trow.size, np.int64)
    dd = np.zeros(trow.size, np.int64)
    dated = np.zeros(trow.size, bool)
    if is_rmc.any():
        r = np.flatnonzero(is_rmc)
        a, b, h = field(trow[r], 9)
        v, e, bd = numbers(buf, a, b)
        ok = h & (b - a == 6) & ~e & ~bd & (v >= 0)
        vi = v.astype(np.int64)
        ddr, mor, yyr = vi // 10000, (vi // 100) % 100, vi % 100
        y[r], mo[r], dd[r] = np.where(yyr < 80, 2000 + yyr, 1900 + yyr), mor, ddr
        dated[r] = ok
    if is_zda.any():
        r = np.flatnonzero(is_zda)
        parts = [numbers(buf, *field(trow[r], k)[:2]) for k in (2, 3, 4)]
        ok = np.ones(r.size, bool)
        for v, e, bd in parts:
            ok &= ~e & ~bd
        dd[r], mo[r], y[r] = (parts[0][0].astype(np.int64), parts[1][0].astype(np.int64),
                              parts[2][0].astype(np.int64))
        dated[r] = ok
    dated &= (dd >= 1) & (dd <= 31) & (mo >= 1) & (mo <= 12) & (y >= 1980) & (y <= 2200)
    sel = tod_ok
    trow, tod, dated, y, mo, dd = trow[sel], tod[sel], dated[sel], y[sel], mo[sel], dd[sel]
    days_of = ((np.clip(y, 1970, 2200) - 1970) * 12 + np.clip(mo, 1, 12) - 1).astype("datetime64[M]").astype(
        "datetime64[D]") + (np.clip(dd, 1, 31) - 1).astype("timedelta64[D]")
    roll = np.zeros(trow.size, np.int64)
    if trow.size > 1:
        roll[1:] = (tod[1:] + 43200 < tod[:-1]).astype(np.int64)
    if trow.size and carry["tod"] is not None:
        roll[0] = int(tod[0] + 43200 < carry["tod"])
    R = np.cumsum(roll)
    idx = np.where(dated, np.arange(trow.size), -1)
    last = np.maximum.accumulate(idx) if idx.size else idx
    if trow.size and (last < 0).any():
        if carry["day"] is None:
            if not dated.any():
                raise ValueError("date")
            f0 = int(np.argmax(dated))
            base_day, base_r = days_of[f0], R[f0]
        else:
            base_day, base_r = carry["day"], 0
    else:
        base_day, base_r = np.datetime64("1970-01-01", "D"), 0
    lc = np.maximum(last, 0)
    day = np.where(last >= 0, days_of[lc] + (R - R[lc]).astype("timedelta64[D]"),
                   base_day + (R - base_r).astype("timedelta64[D]"))
    epoch = day.astype("datetime64[ns]") + np.round(tod * 1e9).astype(np.int64).astype("timedelta64[ns]")
    prev_epoch = carry["epoch"]
    if trow.size:
        carry.update(day=day[-1], tod=float(tod[-1]), epoch=epoch[-1])
    # ---- GSV: every field's value is read once, at the comma (or star) that ends it
    grow = np.flatnonzero((code == _code(b"GSV")) & addr_ok)
    nf = ncomma[grow]
    rem = (nf - 3) % 4
    ng = (nf - 3) // 4
    ok = (nf >= 3) & ((rem == 0) | (rem == 1)) & (ng <= MAX_GROUPS)
    gl, gh = c_lo[grow], c_hi[grow]
    prev_c = np.concatenate([[-1], commas[:-1]]) if commas.size else commas
    vc, ec, fc = _at_boundaries(buf, commas, prev_c)
    last_c = commas[np.maximum(gh - 1, 0)] if commas.size else np.zeros(grow.size, np.int64)
    vs, es, fsf = _at_boundaries(buf, sr[grow], last_c)
    # separators of the GSV lines' fields with each star inserted after its line's commas: field k of
    # the j-th GSV line ends at index gl[j] + j + k (k = 1 .. nf)
    vx, ex, fx = np.insert(vc, gh, vs), np.insert(ec, gh, es), np.insert(fc, gh, fsf)
    px = np.insert(commas, gh, sr[grow])
    base = gl + np.arange(grow.size)

    def gval(rows: np.ndarray, k: int | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(value, empty, bad) of field k (1 = after the address) of GSV rows r (k <= nf[r])."""
        idx = base[rows] + k
        v = vx.take(idx).astype(np.float64)
        e = ex.take(idx)
        slow = np.flatnonzero(~fx.take(idx) & ~e)
        bad = np.zeros(rows.size, bool)
        if slow.size:
            v2, _, b2 = _numbers_general(buf, px[idx[slow] - 1] + 1, px[idx[slow]])
            v[slow], bad[slow] = v2, b2
        return v, e, bad

    allg = np.arange(grow.size)
    kh = np.minimum(np.arange(1, 4)[:, None], np.maximum(nf, 1)[None, :])
    head = [gval(allg, kh[i]) for i in range(3)]
    for v, e, bd in head:
        ok &= ~e & ~bd & (v >= 0) & (v == np.floor(v)) & (nf >= 3)
    nm, mn = head[0][0], head[1][0]
    ok &= (nm >= 1) & (mn >= 1) & (mn <= nm)
    # signal ID (NMEA 4.10): one hex digit, or empty
    sig_pos = sr[grow] - 1
    sig_len = np.where(rem == 1, sr[grow] - last_c - 1, 0)
    sig_byte = np.where(sig_len == 1, buf[np.maximum(sig_pos, 0)], 0)
    ok &= (sig_len == 0) | ((sig_len == 1) & (_hexval(sig_byte) < 16))
    skipped["malformed"] += int((~ok).sum())
    keep_g = np.flatnonzero(ok)
    grow, ng, sig_byte, nm, mn = grow[ok], ng[ok], sig_byte[ok], nm[ok], mn[ok]
    out["n_gsv"] = int(grow.size)
    # multi-sentence groups: the message numbers of consecutive sentences must run 1..numMsg
    if grow.size:
        first_expect = 1 if carry["done"] else carry["next"]
        prev_done = np.concatenate([[carry["done"]], mn[:-1] == nm[:-1]])
        expect = np.where(prev_done, 1, np.concatenate([[first_expect], mn[:-1] + 1]))
        skipped["incomplete_group"] = int((mn != expect).sum())
        carry.update(done=bool(mn[-1] == nm[-1]), next=int(mn[-1]) + 1)
    G = int(ng.max()) if grow.size else 0
    # entries in (line, group) order: line-major over a (lines, G) grid
    if G:
        gi = np.broadcast_to(np.arange(G), (grow.size, G))
        li = np.broadcast_to(np.arange(grow.size)[:, None], (grow.size, G))
        has = gi < ng[:, None]
        ln, gg = li[has], gi[has]
        rows = keep_g[ln]
        sv, sve, svb = gval(rows, 4 + 4 * gg)
        el, ele, elb = gval(rows, 5 + 4 * gg)
        az, aze, azb = gval(rows, 6 + 4 * gg)
        cn, cne, cnb = gval(rows, 7 + 4 * gg)
    else:
        ln = np.zeros(0, np.int64)
        sv = el = az = cn = np.zeros(0)
        sve = svb = ele = elb = aze = azb = cne = cnb = np.zeros(0, bool)
    entry = ~sve.astype(bool)                       # an empty satellite ID: padding, ignored
    bad = entry & (svb.astype(bool) | elb.astype(bool) | azb.astype(bool) | cnb.astype(bool)
                   | (sv != np.floor(sv)) | (sv < 1) | (sv > 999))
    skipped["malformed"] += int(bad.sum())
    entry &= ~bad
    # talker + number -> system, prn (Python per distinct pair)
    row = grow[ln]
    line_talker = (buf[st[grow] + 1].astype(np.int64) << 8) | buf[st[grow] + 2]
    tal_u, tal_inv = np.unique(line_talker, return_inverse=True)       # a few talkers per log
    sys_tab = np.full((tal_u.size, 1000), "", "U1")
    prn_tab = np.zeros((tal_u.size, 1000), np.int64)
    for i, tc in enumerate(tal_u.tolist()):
        sys_tab[i], prn_tab[i] = _talker_table(chr(tc >> 8) + chr(tc & 255), satellite)
    tid = tal_inv.ravel()[ln]
    svi = np.where(entry, sv, 0).astype(np.int64)
    system, prn = sys_tab[tid, svi], prn_tab[tid, svi]
    known = entry & (system != "")
    skipped["talker"] += int((entry & ~known).sum())
    pos_ok = known & ~ele.astype(bool) & ~aze.astype(bool) & (np.abs(el) <= 90) & (az >= 0) & (az <= 360)
    skipped["no_position"] += int((known & ~pos_ok).sum())
    ti = np.searchsorted(trow, row, side="right") - 1
    if prev_epoch is not None:           # before this chunk's first time sentence: the previous chunk's last
        epoch = np.concatenate([[prev_epoch], epoch])
        ti = ti + 1
    timed = ti >= 0
    skipped["no_time"] += int((pos_ok & ~timed).sum())
    k = pos_ok & timed
    sig_tab = np.array([""] + [chr(c) for c in range(1, 256)], "U1")
    out.update(time=epoch[ti[k]], system=system[k], prn=prn[k], azimuth=np.where(az == 360, 0.0, az)[k],
               elevation=el[k],
               cn0=np.where(cne.astype(bool), 0.0, cn)[k], signal=sig_tab[sig_byte[ln[k]]])
    return out

//! The fused exposure-fusion engine: the saturation detection and the
//! two-exposure blend of `chromaseg.exposure.fuse` (8-bit frames) run on
//! a [`FusionWorkspace`] that owns every scratch plane, sized for one
//! frame shape and reused for every later frame of that shape.
//!
//! The engine executes the same arithmetic as the composed kernels
//! ([`luminance`](crate::color::luminance),
//! [`activity_spatial`](crate::fusion::activity_spatial),
//! [`median_filter`](crate::fusion::median_filter),
//! [`saturation_classes`](super::saturation_classes), the binary
//! morphology, [`fusion_weights`](super::fusion_weights), the low-pass
//! radiometric alignment, [`laplacian_blend`](crate::fusion::laplacian_blend)
//! and [`finish_u8`](super::finish_u8)) operation for operation, so its
//! output is bit-identical to theirs; what it removes is the glue: one
//! call per frame half instead of ~25, no checks between stages, no
//! fresh full-frame temporaries (the secondary's radiometric table is
//! applied to rows as the first REDUCE reads them, never to a whole
//! frame), and the primary and secondary planes of a stage are computed
//! in one parallel region.
//!
//! Two calls per frame: [`FusionWorkspace::detect`] (the primary's luma,
//! activity, median, classes and morphology, and the channel histograms
//! of both frames for the radiometric table, which the caller estimates
//! from them) and [`FusionWorkspace::blend`] (the secondary's activity,
//! the weights, the aligned low-pass band, the pyramid blend and the
//! rounding into the output).

use super::{
    class_masks_into, finish_rows, histograms_of, weights_into, Protect, SaturationParams, WeightParams,
};
use crate::filter::open_then_dilate;
use crate::fusion::{
    activity_into, blend_map, fill_vec, gaussian_blur, gaussian_kernel, median_into, pyr_down_gen_into,
    pyr_down_into, pyr_up_into, BlendScratch, BlurParams, Geom,
};
use crate::{Error, Result};
use ndarray::{ArrayView2, ArrayView3, ArrayViewMut2};

/// How the secondary's weight is formed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WeightMode {
    /// chromaseg's soft weights ([`fusion_weights`](super::fusion_weights)).
    Activity(WeightParams),
    /// The paper's binary replacement inside the saturation mask (where the
    /// secondary is not clipped itself), blurred with a Gaussian of σ =
    /// `feather` px when `feather > 0`.
    Mask {
        /// σ of the feathering blur (0: none).
        feather: f64,
    },
}

/// The per-workspace parameters of the engine (those of `FusionParams`
/// that do not change from frame to frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EngineParams {
    /// Diffusion time N of the spatial activity (σ = √(2N)).
    pub n: f64,
    /// Kernel radius of the activity's Gaussian, in σ.
    pub truncate: f64,
    /// Odd median size (1: none).
    pub median_size: usize,
    /// The saturation classes.
    pub saturation: SaturationParams,
    /// Radius (disk) of the opening of each class mask (0: none).
    pub opening: usize,
    /// Radius (disk) of the dilation of each class mask (0: none).
    pub dilation: usize,
    /// The secondary's weights.
    pub weights: WeightMode,
    /// Levels of the blend's pyramids, the base included.
    pub levels: usize,
    /// REDUCE steps of the low-pass band of the radiometric alignment
    /// (`alignment_band = "base"`).
    pub alignment_level: usize,
}

/// The per-frame radiometric alignment of the secondary.
#[derive(Clone, Copy, Debug)]
pub enum Alignment<'a> {
    /// None: the secondary blended as it is.
    None,
    /// `A = table[s]` for every pixel (`C × 256` values).
    Full(&'a [f32]),
    /// `A = s + lowpass(table[s])`, the table holding λ·(g − identity)
    /// (`C × 256` values): only the low-pass band is aligned.
    Base(&'a [f32]),
}

/// What [`FusionWorkspace::detect`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// Over-exposed pixels after morphology.
    pub over: u64,
    /// Under-exposed pixels after morphology (not over).
    pub under: u64,
    /// max |a| of the primary's enhanced activity.
    pub max_activity: f32,
}

/// Scratch planes and pyramids of the engine for one frame shape.
#[derive(Debug)]
pub struct FusionWorkspace {
    g: Geom,
    params: EngineParams,
    kernel: Vec<f32>,
    luma_p: Vec<f32>,
    luma_s: Vec<f32>,
    act_p: Vec<f32>,
    act_s: Vec<f32>,
    tmp: Vec<f32>,
    over: Vec<bool>,
    under: Vec<bool>,
    low: Vec<f32>,
    low_pyr: Vec<Vec<f32>>,
    scratch: BlendScratch,
    hist_p: Vec<u64>,
    hist_s: Vec<u64>,
    times: [f64; PASSES.len()],
    amax_p: f32,
    detected: bool,
}

/// The names of the engine's passes, in the order of
/// [`FusionWorkspace::pass_times`].
pub const PASSES: [&str; 9] = [
    "luma+activity",
    "median",
    "classes",
    "morphology",
    "histograms",
    "secondary activity",
    "weights",
    "aligned low-pass",
    "pyramid blend + finish",
];

/// Seconds since `t`, and `t` moved to now.
fn lap(t: &mut std::time::Instant) -> f64 {
    let now = std::time::Instant::now();
    let d = now.duration_since(*t).as_secs_f64();
    *t = now;
    d
}

fn check_params(p: &EngineParams) -> Result<()> {
    if !(p.n.is_finite() && p.n > 0.0) {
        return Err(Error::param("n", format!("must be finite and > 0, got {}", p.n)));
    }
    if p.median_size == 0 || p.median_size % 2 == 0 || p.median_size > 1001 {
        return Err(Error::param(
            "median_size",
            format!("must be odd, in 1..=1001, got {}", p.median_size),
        ));
    }
    if p.levels == 0 {
        return Err(Error::param("levels", "must be >= 1, got 0"));
    }
    if let WeightMode::Mask { feather } = p.weights {
        if !(feather.is_finite() && feather >= 0.0) {
            return Err(Error::param(
                "feather",
                format!("must be finite and >= 0, got {feather}"),
            ));
        }
    }
    Ok(())
}

impl FusionWorkspace {
    /// A workspace for `(h, w)` frames of `c` channels (1 or 3).
    ///
    /// # Errors
    /// [`Error::Empty`] for no pixel, [`Error::Parameter`] for another
    /// channel count or a bad parameter.
    pub fn new(h: usize, w: usize, c: usize, params: EngineParams) -> Result<Self> {
        if h == 0 || w == 0 {
            return Err(Error::Empty {
                what: "frame",
                shape: format!("({h}, {w}, {c})"),
            });
        }
        if c != 1 && c != 3 {
            return Err(Error::param("channels", format!("must be 1 or 3, got {c}")));
        }
        if h.checked_mul(w)
            .and_then(|n| n.checked_mul(c))
            .is_none_or(|n| n > isize::MAX as usize / 8)
        {
            return Err(Error::param("shape", format!("({h}, {w}, {c}) is too large")));
        }
        check_params(&params)?;
        let kernel = gaussian_kernel((2.0 * params.n).sqrt(), params.truncate)?;
        // The planes are allocated by the first detection, sized by the frame
        // it is given (which must match), never by the declared shape alone.
        Ok(FusionWorkspace {
            g: Geom { h, w, c },
            params,
            kernel,
            luma_p: Vec::new(),
            luma_s: Vec::new(),
            act_p: Vec::new(),
            act_s: Vec::new(),
            tmp: Vec::new(),
            over: Vec::new(),
            under: Vec::new(),
            low: Vec::new(),
            low_pyr: Vec::new(),
            scratch: BlendScratch::default(),
            hist_p: Vec::new(),
            hist_s: Vec::new(),
            times: [0.0; PASSES.len()],
            amax_p: 0.0,
            detected: false,
        })
    }

    /// The frame shape `(h, w, c)` this workspace is for.
    pub fn shape(&self) -> (usize, usize, usize) {
        (self.g.h, self.g.w, self.g.c)
    }

    /// The parameters.
    pub fn params(&self) -> &EngineParams {
        &self.params
    }

    /// Seconds spent in each pass ([`PASSES`]) by the last
    /// [`detect`](Self::detect) and [`blend`](Self::blend) (a pass that did
    /// not run reports 0).
    pub fn pass_times(&self) -> &[f64; PASSES.len()] {
        &self.times
    }

    fn check_frame(&self, what: &'static str, f: &[u8]) -> Result<()> {
        if f.len() != self.g.len() {
            return Err(Error::Shape {
                what,
                expected: format!(
                    "{} samples ({}, {}, {})",
                    self.g.len(),
                    self.g.h,
                    self.g.w,
                    self.g.c
                ),
                got: format!("{} samples", f.len()),
            });
        }
        Ok(())
    }

    fn check_plane(&self, what: &'static str, n: usize) -> Result<()> {
        if n != self.g.h * self.g.w {
            return Err(Error::Shape {
                what,
                expected: format!("({}, {})", self.g.h, self.g.w),
                got: format!("{n} values"),
            });
        }
        Ok(())
    }

    /// Luma (unit scale) and enhanced activity of one frame, into
    /// `luma` / `act` (`tmp` is scratch). `given`: an activity computed
    /// elsewhere (the FFT path), used instead of the spatial one.
    #[allow(clippy::too_many_arguments)]
    fn luma_activity(
        g: Geom,
        p: &EngineParams,
        k: &[f32],
        f: &[u8],
        given: Option<&[f32]>,
        luma: &mut [f32],
        act: &mut Vec<f32>,
        tmp: &mut Vec<f32>,
    ) -> (f64, f64) {
        let mut t = std::time::Instant::now();
        let (h, w) = (g.h, g.w);
        if g.c == 3 {
            let src = ArrayView3::from_shape((h, w, 3), f).expect("checked length");
            let dst = ArrayViewMut2::from_shape((h, w), luma).expect("checked length");
            crate::color::luminance_into(src, dst).expect("shapes match");
        } else {
            let unit: [f32; 256] = std::array::from_fn(|i| i as f32 / 255.0);
            for (o, &v) in luma.iter_mut().zip(f) {
                *o = unit[v as usize];
            }
        }
        match given {
            Some(a) => {
                act.clear();
                act.extend_from_slice(a);
            }
            None if k.len() == 1 => {
                act.clear();
                act.resize(h * w, 0.0);
            }
            None => {
                let two_pi = 2.0 * std::f64::consts::PI;
                fill_vec(act, h * w, |dst| {
                    if g.c == 1 {
                        activity_into(f, h, w, k, ((1.0 / 255.0) / two_pi) as f32, dst)
                    } else {
                        activity_into(&*luma, h, w, k, (1.0 / two_pi) as f32, dst)
                    }
                });
            }
        }
        let t_act = lap(&mut t);
        if p.median_size > 1 {
            tmp.resize(h * w, 0.0);
            median_into(act, h, w, p.median_size, tmp);
            std::mem::swap(act, tmp);
        }
        (t_act, lap(&mut t))
    }

    /// The saturation detection of the primary (`prim`: the `h · w · c`
    /// samples, row-major) and the channel histograms of both frames.
    /// Afterwards [`activity`](Self::activity), [`over`](Self::over),
    /// [`under`](Self::under) and the histograms hold this frame's.
    ///
    /// `activity`: the primary's raw activity when computed elsewhere (the
    /// FFT path); the median is applied here. `secondary`: when given, its
    /// histograms are counted too ([`histograms`](Self::histograms)).
    ///
    /// # Errors
    /// [`Error::Shape`] when a frame or plane does not match the workspace.
    pub fn detect(
        &mut self,
        prim: &[u8],
        secondary: Option<&[u8]>,
        activity: Option<&[f32]>,
    ) -> Result<Detection> {
        self.check_frame("primary", prim)?;
        if let Some(s) = secondary {
            self.check_frame("secondary", s)?;
        }
        if let Some(a) = activity {
            self.check_plane("activity", a.len())?;
        }
        let g = self.g;
        let (h, w) = (g.h, g.w);
        let p = self.params;
        self.detected = false;
        for v in [
            &mut self.luma_p,
            &mut self.luma_s,
            &mut self.act_p,
            &mut self.act_s,
            &mut self.tmp,
        ] {
            v.resize(h * w, 0.0);
        }
        self.over.resize(h * w, false);
        self.under.resize(h * w, false);
        self.times = [0.0; PASSES.len()];
        let (ta, tm) = Self::luma_activity(
            g,
            &p,
            &self.kernel,
            prim,
            activity,
            &mut self.luma_p,
            &mut self.act_p,
            &mut self.tmp,
        );
        self.times[0] = ta;
        self.times[1] = tm;
        let mut t = std::time::Instant::now();
        let (_, _, amax) = class_masks_into(
            &self.luma_p,
            &self.act_p,
            h,
            w,
            &p.saturation,
            &mut self.over,
            &mut self.under,
        );
        self.amax_p = amax;
        self.times[2] = lap(&mut t);
        let (over, under) = (&self.over, &self.under);
        let mut both = crate::parallel::map_indices(2, |i| {
            morph(if i == 0 { over } else { under }, h, w, p.opening, p.dilation)
        });
        let under = both.pop().expect("two masks");
        let over = both.pop().expect("two masks");
        if let Some(m) = over {
            self.over = m;
        }
        if let Some(m) = under {
            self.under = m;
        }
        let (mut n_over, mut n_under) = (0u64, 0u64);
        for (o, u) in self.over.iter().zip(self.under.iter_mut()) {
            *u &= !*o;
            n_over += *o as u64;
            n_under += *u as u64;
        }
        self.times[3] = lap(&mut t);
        self.hist_p = histograms_of(prim, h, w, g.c);
        self.hist_s = match secondary {
            Some(s) => histograms_of(s, h, w, g.c),
            None => Vec::new(),
        };
        self.times[4] = lap(&mut t);
        self.detected = true;
        Ok(Detection {
            over: n_over,
            under: n_under,
            max_activity: amax,
        })
    }

    /// The primary's enhanced activity (`h · w`), from the last
    /// [`detect`](Self::detect).
    pub fn activity(&self) -> &[f32] {
        &self.act_p
    }

    /// The over-exposed mask of the last detection.
    pub fn over(&self) -> &[bool] {
        &self.over
    }

    /// The under-exposed mask of the last detection.
    pub fn under(&self) -> &[bool] {
        &self.under
    }

    /// The channel histograms (`c · 256`) of the primary and the secondary
    /// of the last detection (the secondary's empty if it was not given).
    pub fn histograms(&self) -> (&[u64], &[u64]) {
        (&self.hist_p, &self.hist_s)
    }

    /// Blend the secondary into the primary after [`detect`](Self::detect)
    /// on the same primary: weights into `weights` (`h · w`), the restored
    /// frame into `out` (`h · w · c`).
    ///
    /// `activity`: the secondary's raw activity when computed elsewhere;
    /// `cover`: pixels the (warped) secondary covers (weights are 0
    /// elsewhere); `protect`: the roll-off of restored values.
    ///
    /// # Errors
    /// [`Error::Shape`] for planes or frames of another shape or a table
    /// that is not `c × 256`, [`Error::Parameter`] for a bad `protect`.
    #[allow(clippy::too_many_arguments)]
    pub fn blend(
        &mut self,
        prim: &[u8],
        sec: &[u8],
        alignment: Alignment<'_>,
        activity: Option<&[f32]>,
        cover: Option<&[bool]>,
        protect: Option<Protect>,
        weights: &mut [f32],
        out: &mut [u8],
    ) -> Result<()> {
        if !self.detected {
            return Err(Error::param(
                "primary",
                "blend needs a detect of the same primary first",
            ));
        }
        self.check_frame("primary", prim)?;
        self.check_frame("secondary", sec)?;
        self.check_frame("output", out)?;
        self.check_plane("weights", weights.len())?;
        if let Some(a) = activity {
            self.check_plane("activity", a.len())?;
        }
        if let Some(m) = cover {
            self.check_plane("cover", m.len())?;
        }
        if let Alignment::Full(t) | Alignment::Base(t) = alignment {
            if t.len() != 256 * self.g.c {
                return Err(Error::Shape {
                    what: "table",
                    expected: format!("({}, 256)", self.g.c),
                    got: format!("{} values", t.len()),
                });
            }
        }
        if let Some(pr) = &protect {
            if !(pr.knee.is_finite() && pr.top.is_finite() && pr.top > pr.knee) {
                return Err(Error::param(
                    "protect",
                    format!("top ({}) must exceed knee ({})", pr.top, pr.knee),
                ));
            }
        }
        let g = self.g;
        let (h, w, c) = (g.h, g.w, g.c);
        let p = self.params;
        for v in &mut self.times[5..] {
            *v = 0.0;
        }
        // weights
        let mut t = std::time::Instant::now();
        match p.weights {
            WeightMode::Activity(wp) => {
                let (ta, tm) = Self::luma_activity(
                    g,
                    &p,
                    &self.kernel,
                    sec,
                    activity,
                    &mut self.luma_s,
                    &mut self.act_s,
                    &mut self.tmp,
                );
                self.times[5] = ta + tm;
                t = std::time::Instant::now();
                weights_into(
                    &self.luma_p,
                    &self.luma_s,
                    &self.act_p,
                    &self.act_s,
                    h,
                    w,
                    &wp,
                    Some(self.amax_p),
                    weights,
                );
            }
            WeightMode::Mask { feather } => {
                luma_only(g, sec, &mut self.luma_s);
                let s = &p.saturation;
                let (hi, lo) = (s.clip_high.min(0.98), s.clip_low.max(0.02));
                for (((o, &ov), &un), &y) in weights
                    .iter_mut()
                    .zip(&self.over)
                    .zip(&self.under)
                    .zip(&self.luma_s)
                {
                    *o = ((ov & (y < hi)) | (un & (y > lo))) as u8 as f32;
                }
                if feather > 0.0 {
                    let view = ArrayView2::from_shape((h, w), &*weights).expect("checked length");
                    let blurred = gaussian_blur(
                        view,
                        &BlurParams {
                            sigma: feather,
                            truncate: 4.0,
                        },
                    )?;
                    for (o, &v) in weights.iter_mut().zip(blurred.iter()) {
                        *o = v.clamp(0.0, 1.0);
                    }
                }
            }
        }
        if let Some(m) = cover {
            for (o, &k) in weights.iter_mut().zip(m) {
                if !k {
                    *o = 0.0;
                }
            }
        }
        self.times[6] = lap(&mut t);
        // the blend, finished (roll-off, rounding) row by row into `out`
        let row = g.row();
        let levels = p.levels;
        let wts: &[f32] = weights;
        let pr = protect.as_ref();
        if let Alignment::Base(t) = alignment {
            let mut tl = std::time::Instant::now();
            lowpass_table(g, sec, t, p.alignment_level, &mut self.low_pyr, &mut self.low);
            self.times[7] = lap(&mut tl);
        }
        let low = &self.low;
        blend_map(
            g,
            levels,
            wts,
            // D = A − B per row, A the secondary through the alignment
            #[inline(always)]
            |y: usize, buf: &mut [f32]| {
                let (ra, rb) = (&sec[y * row..(y + 1) * row], &prim[y * row..(y + 1) * row]);
                match alignment {
                    Alignment::None => {
                        for ((o, &x), &v) in buf.iter_mut().zip(ra).zip(rb) {
                            *o = x as f32 - v as f32;
                        }
                    }
                    Alignment::Full(t) => table_diff(t, c, ra, rb, buf),
                    Alignment::Base(_) => {
                        let lr = &low[y * row..(y + 1) * row];
                        for (((o, &x), &l), &v) in buf.iter_mut().zip(ra).zip(lr).zip(rb) {
                            *o = (x as f32 + l) - v as f32;
                        }
                    }
                }
            },
            #[inline(always)]
            |y: usize, buf: &mut [f32]| u8_row(&prim[y * row..(y + 1) * row], buf),
            &mut self.scratch,
            out,
            row,
            #[inline(always)]
            |y: usize, r: &mut [f32], o: &mut [u8]| finish_rows(r, Some(&wts[y * w..(y + 1) * w]), c, pr, o),
        );
        self.times[8] = lap(&mut t) - self.times[7];
        Ok(())
    }
}

/// A row of `u8` samples as `f32`.
#[inline(always)]
fn u8_row(src: &[u8], buf: &mut [f32]) {
    for (o, &v) in buf.iter_mut().zip(src) {
        *o = v as f32;
    }
}

/// `table[a] − b` per channel (`c · 256` table).
#[inline(always)]
fn table_diff(t: &[f32], c: usize, ra: &[u8], rb: &[u8], buf: &mut [f32]) {
    if c == 3 {
        let (t0, t1, t2) = (&t[..256], &t[256..512], &t[512..768]);
        for ((o, x), y) in buf
            .chunks_exact_mut(3)
            .zip(ra.chunks_exact(3))
            .zip(rb.chunks_exact(3))
        {
            o[0] = t0[x[0] as usize] - y[0] as f32;
            o[1] = t1[x[1] as usize] - y[1] as f32;
            o[2] = t2[x[2] as usize] - y[2] as f32;
        }
    } else {
        let t0 = &t[..256];
        for ((o, &x), &y) in buf.iter_mut().zip(ra).zip(rb) {
            *o = t0[x as usize] - y as f32;
        }
    }
}

/// The luma of a frame alone (unit scale).
fn luma_only(g: Geom, f: &[u8], luma: &mut [f32]) {
    if g.c == 3 {
        let src = ArrayView3::from_shape((g.h, g.w, 3), f).expect("checked length");
        let dst = ArrayViewMut2::from_shape((g.h, g.w), luma).expect("checked length");
        crate::color::luminance_into(src, dst).expect("shapes match");
    } else {
        let unit: [f32; 256] = std::array::from_fn(|i| i as f32 / 255.0);
        for (o, &v) in luma.iter_mut().zip(f) {
            *o = unit[v as usize];
        }
    }
}

/// Opening (radius `opening`) then dilation (radius `dilation`) with disks
/// (as `chromaseg.exposure` composes them), packed once; None when the mask
/// is empty (nothing changes it) or both radii are 0.
fn morph(m: &[bool], h: usize, w: usize, opening: usize, dilation: usize) -> Option<Vec<bool>> {
    if (opening == 0 && dilation == 0) || !m.iter().any(|&v| v) {
        return None;
    }
    Some(open_then_dilate(m, h, w, opening, dilation))
}

/// The aligned low-pass band `EXPANDⁿ(REDUCEⁿ(table[s]))` into `low`
/// (`n` = `level` REDUCE steps, fewer when a side reaches 1), with the
/// table applied to rows as the first REDUCE reads them.
fn lowpass_table(g: Geom, s: &[u8], t: &[f32], level: usize, pyr: &mut Vec<Vec<f32>>, low: &mut Vec<f32>) {
    let row = g.row();
    let c = g.c;
    let mut geoms = vec![g];
    while geoms.len() <= level {
        let last = *geoms.last().expect("non-empty");
        if last.h.min(last.w) < 2 {
            break;
        }
        geoms.push(crate::fusion::down_geom(last));
    }
    let steps = geoms.len() - 1;
    if steps == 0 {
        fill_vec(low, g.len(), |dst| {
            for (y, o) in dst.chunks_exact_mut(row).enumerate() {
                let mut buf = vec![0.0f32; row];
                table_row(t, c, &s[y * row..(y + 1) * row], &mut buf);
                for (o, v) in o.iter_mut().zip(buf) {
                    o.write(v);
                }
            }
        });
        return;
    }
    pyr.resize_with(steps + 1, Vec::new);
    fill_vec(&mut pyr[1], geoms[1].len(), |dst| {
        pyr_down_gen_into(
            g,
            #[inline(always)]
            |y: usize, buf: &mut [f32]| table_row(t, c, &s[y * row..(y + 1) * row], buf),
            dst,
        )
    });
    for l in 2..=steps {
        let (lo, hi) = pyr.split_at_mut(l);
        fill_vec(&mut hi[0], geoms[l].len(), |dst| {
            pyr_down_into(&lo[l - 1], geoms[l - 1], dst)
        });
    }
    // back up: level steps → steps − 1 → … → 1 in the pyramid's own
    // buffers (each expanded level replaces the reduced one), then 0 into `low`
    for l in (1..steps).rev() {
        let (lo, hi) = pyr.split_at_mut(l + 1);
        let gl = geoms[l];
        fill_vec(&mut lo[l], gl.len(), |dst| {
            pyr_up_into(&hi[0], geoms[l + 1], gl.h, gl.w, |_, _| {}, dst)
        });
    }
    fill_vec(low, g.len(), |dst| {
        pyr_up_into(&pyr[1], geoms[1], g.h, g.w, |_, _| {}, dst)
    });
}

/// `table[s]` per channel for one row.
#[inline(always)]
fn table_row(t: &[f32], c: usize, s: &[u8], buf: &mut [f32]) {
    if c == 3 {
        let (t0, t1, t2) = (&t[..256], &t[256..512], &t[512..768]);
        for (o, x) in buf.chunks_exact_mut(3).zip(s.chunks_exact(3)) {
            o[0] = t0[x[0] as usize];
            o[1] = t1[x[1] as usize];
            o[2] = t2[x[2] as usize];
        }
    } else {
        let t0 = &t[..256];
        for (o, &x) in buf.iter_mut().zip(s) {
            *o = t0[x as usize];
        }
    }
}

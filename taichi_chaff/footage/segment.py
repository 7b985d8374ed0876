"""Segmentation of the chaff cloud in thermal frames (docs/compare.md, "Segmentation").

A ``Segmenter`` is built from the frames before launch: their per-pixel median is the
background, their frame-to-frame differences give the noise, and the bright blob that
moves through them is the carrier (with its plume), tracked at constant image velocity
and excluded from every later frame. ``segment`` detects every source above k sigma of
the matched-filtered residual, a lone sub-pixel foil as well as a dense cloud, keeps
the pixels of each above half its local peak, and closes them into the cloud mask.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

import cv2
import numpy as np
from pydantic import Field
from scipy.spatial import cKDTree
from scipy.special import ndtri

from taichi_chaff.scenario.base import Strict

MAD_TO_SIGMA = 1.4826  # sigma of a normal distribution per median absolute deviation
FWHM_TO_SIGMA = 1.0 / (2.0 * np.sqrt(2.0 * np.log(2.0)))
# Counts. Noiseless or coarsely quantised frames flicker by +-1 count where the
# background lies near half a count; rows of equal background flicker together, so
# the floor also holds after the filter, which does not average that down.
SIGMA_FLOOR = 0.5
# k_sigma auto: the expected number of noise pixels above the threshold in a frame, with
# every pixel counted as an independent Gaussian trial (constant false-alarm rate, as in
# infrared search and track; it gives k = 5.8 for 640 x 512 pixels).
FALSE_ALARMS = 1e-3
MASK_SPACINGS = 3.0  # auto mask radius: this many median nearest-detection distances
MIN_REACH_PX = 2  # least radius of the local peak a cloud pixel is held against (blob edges)
# Carrier track: the least normalised cross-correlation of its template that counts as a
# sighting, the gain of the velocity update (an alpha-beta tracker with alpha = 1), and the
# least search radius around the prediction, px.
MATCH_MIN = 0.5
VELOCITY_GAIN = 0.5
GATE_PX = 3


class Segment(Strict):
    """Segmentation settings (the camera YAML's ``segment:``)."""

    # threshold, in sigmas of the filtered residual; auto: FALSE_ALARMS per frame
    k_sigma: Annotated[float, Field(gt=0, le=100)] | Literal["auto"] = "auto"
    filter_fwhm_px: Annotated[float, Field(ge=0, le=20)] = 2.0  # Gaussian matched filter; 0: none
    edge: Annotated[float, Field(gt=0, lt=1)] = 0.5  # of the brightest residual within reach
    mask_px: Annotated[int, Field(ge=0, le=200)] | Literal["auto"] = "auto"  # closing radius
    background_frames: Annotated[int, Field(ge=2)] = 5  # launch_frame: auto looks after these
    carrier: Literal["track", "none"] = "track"
    carrier_margin_px: Annotated[int, Field(ge=0, le=200)] = 3  # grown around the carrier
    carrier_hot: Annotated[float, Field(gt=0, le=1)] = 0.7  # fraction of its peak to follow


def _disc(r: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * r + 1, 2 * r + 1))


def mad_sigma(x: np.ndarray) -> float:
    """Robust sigma: 1.4826 x the median absolute deviation (Hampel, J. Am. Stat. Assoc. 69
    (1974) 383), blind to the few pixels a carrier or a cloud occupies; at least the floor."""
    if not x.size:
        return SIGMA_FLOOR
    return max(MAD_TO_SIGMA * float(np.median(np.abs(x - np.median(x)))), SIGMA_FLOOR)


def close_mask(pixels: np.ndarray, r: float) -> np.ndarray:
    """Morphological closing with a disc of radius r (px), from two Euclidean distance
    transforms: the pixel form of the alpha hull of the pixels (Edelsbrunner, Kirkpatrick
    & Seidel, IEEE Trans. Inf. Theory 29 (1983) 551), where no empty disc of radius r fits."""
    if r <= 0 or not pixels.any():
        return pixels.copy()
    near = cv2.distanceTransform((~pixels).astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE) <= r
    return cv2.distanceTransform(near.astype(np.uint8), cv2.DIST_L2, cv2.DIST_MASK_PRECISE) > r


@dataclass
class Cut:
    """The segmentation of one frame."""

    resid: np.ndarray  # background-subtracted counts
    above: np.ndarray  # filtered residual above the threshold: every detection's footprint
    pixels: np.ndarray  # the cloud pixels: those of ``above`` at or above edge x local peak
    peaks: np.ndarray  # (n, 2) (u, v) of the detections (local maxima of the filtered residual)
    mask: np.ndarray  # ``pixels`` closed with a disc of radius ``mask_px``: the cloud's outline
    mask_px: float
    excluded: np.ndarray  # carrier and other pixels not measured
    carrier_tracked: float  # 1: carrier found (or predicted outside the frame), 0: lost, NaN: none
    noise: float  # sigma of the filtered residual: the threshold is k_sigma times it
    level: float  # detection level: peak counts of a one-pixel point source at the threshold


@dataclass
class CarrierBlob:
    """The carrier's blob, placed as at its brightest sighting (hot-core centroid ``c0``),
    and its image motion."""

    blob: np.ndarray  # uint8, all sightings aligned on c0, grown by the margin
    c0: np.ndarray  # (u, v)
    p0: np.ndarray  # position at frame 0 ...
    vel: np.ndarray  # ... and velocity, px per frame
    peak: float  # peak residual, counts
    half: int  # half the blob's bounding box
    template: np.ndarray  # float32 residual of the brightest sighting over the blob's box
    anchor: np.ndarray  # (u, v) of c0 in the template


class Track:
    """The carrier followed frame by frame from its pre-launch line: each frame's
    prediction (last position plus velocity) is searched, within the gate, for the
    template's best normalised cross-correlation (``cv2.TM_CCOEFF_NORMED``); a match of at
    least MATCH_MIN is a sighting, which sets the position and corrects the velocity by
    VELOCITY_GAIN of the miss (so a changing image speed is followed); without one the
    carrier is lost there and coasts on its velocity. Frames are visited in order."""

    def __init__(self, carrier: CarrierBlob, last_frame: int, shape: tuple[int, int]):
        self.c, self.shape = carrier, shape
        self.j, self.p, self.v = last_frame, carrier.p0 + carrier.vel * last_frame, carrier.vel.copy()
        self.misses = 0
        self.seen: dict[int, tuple[np.ndarray, float]] = {}

    def _match(self, resid: np.ndarray, pred: np.ndarray, gate: float) -> np.ndarray | None:
        th, tw = self.c.template.shape
        g = int(np.ceil(gate))
        pad = cv2.copyMakeBorder(resid.astype(np.float32), th + g, th + g, tw + g, tw + g,
                                 cv2.BORDER_CONSTANT, value=0.0)
        x0 = int(round(pred[0] - self.c.anchor[0])) + tw  # template origin at the prediction, padded
        y0 = int(round(pred[1] - self.c.anchor[1])) + th
        if not (0 <= x0 <= pad.shape[1] - tw - 2 * g and 0 <= y0 <= pad.shape[0] - th - 2 * g):
            return None
        win = pad[y0:y0 + th + 2 * g, x0:x0 + tw + 2 * g]
        if win.std() == 0:
            return None
        score = cv2.matchTemplate(win, self.c.template, cv2.TM_CCOEFF_NORMED)
        _, best, _, (bx, by) = cv2.minMaxLoc(score)
        if not best >= MATCH_MIN:
            return None
        origin = np.array([x0 + bx - tw - g + _vertex(score[by, max(bx - 1, 0):bx + 2], bx),
                           y0 + by - th - g + _vertex(score[max(by - 1, 0):by + 2, bx], by)])
        return origin + self.c.anchor

    def inside(self, p: np.ndarray) -> bool:
        """Some of the carrier's blob lies in the frame at position p."""
        h, w = self.shape
        return -self.c.half < p[0] < w + self.c.half and -self.c.half < p[1] < h + self.c.half

    def whole(self, p: np.ndarray) -> bool:
        """The template placed at p lies wholly inside the frame."""
        h, w = self.shape
        th, tw = self.c.template.shape
        x, y = p - self.c.anchor
        return 0 <= x and x + tw <= w and 0 <= y and y + th <= h

    def at(self, j: int, resid: np.ndarray) -> tuple[np.ndarray, float]:
        """(u, v) of the carrier at frame j and whether it is tracked: 1 where found or
        predicted at least partly outside the frame, 0 where lost."""
        if j in self.seen:
            return self.seen[j]
        if j <= self.j:
            return self.p + self.v * (j - self.j), np.nan
        steps = j - self.j
        pred = self.p + self.v * steps
        gate = max(GATE_PX, 0.5 * float(np.hypot(*self.v))) * (1 + self.misses) * steps
        whole = self.whole(pred)
        found = self._match(resid, pred, gate) if self.inside(pred) else None
        if found is not None:
            if whole:  # a template cut by the frame's edge shifts the match: no velocity from it
                self.v = self.v + VELOCITY_GAIN * (found - pred) / steps
            self.p, self.misses, tracked = found, 0, 1.0
        else:  # coasting; lost only where the whole carrier should be in the frame
            self.p, self.misses = pred, self.misses + whole
            tracked = 0.0 if whole else 1.0
        self.j = j
        self.seen[j] = (self.p, tracked)
        return self.seen[j]


def _vertex(row: np.ndarray, at: int) -> float:
    """Sub-pixel offset of a peak from the vertex of the parabola through three samples
    (0 at the border)."""
    if len(row) < 3 or at == 0:
        return 0.0
    a, b, c = row
    den = a - 2 * b + c
    return float(np.clip(0.5 * (a - c) / den, -0.5, 0.5)) if den < 0 else 0.0


class Segmenter:
    def __init__(self, pre: np.ndarray, valid: np.ndarray, seg: Segment, track: bool = True):
        self.seg, self.valid = seg, valid
        self.background = np.median(pre, axis=0)
        s = seg.filter_fwhm_px * FWHM_TO_SIGMA
        self.kernel = cv2.getGaussianKernel(2 * int(np.ceil(3 * s)) + 1, s) if s > 0 else None
        # the filter's reach: a pixel above the threshold has its source within it
        self.reach = max(int(np.ceil(3 * s)), MIN_REACH_PX)
        # Frame-to-frame differences hold sqrt(2) sigma of noise and no scene. A residual
        # against the median of n frames has the variance of a single frame times
        # 1 + pi/2n (asymptotic variance of the sample median, Laplace).
        diffs = np.diff(pre, axis=0) / np.sqrt(2.0)
        self.sigma = mad_sigma(diffs[:, valid])
        fd = np.stack([self.filter(d) for d in diffs]) if len(diffs) else diffs
        self.sigma_f = mad_sigma(fd[:, valid]) * np.sqrt(1.0 + np.pi / (2 * len(pre)))
        # peak counts of a one-pixel point source whose filtered peak is 1 count
        self.per_count = 1.0 if self.kernel is None else 1.0 / float(self.kernel.max()) ** 2
        self.k = (float(-ndtri(FALSE_ALARMS / max(np.count_nonzero(valid), 1)))
                  if seg.k_sigma == "auto" else seg.k_sigma)
        self.carrier = self._track(pre - self.background) if track and seg.carrier == "track" else None
        self.track = Track(self.carrier, len(pre) - 1, valid.shape) if self.carrier is not None else None

    def filter(self, img: np.ndarray) -> np.ndarray:
        """The PSF-matched filter: a unit-sum Gaussian of FWHM filter_fwhm_px (the default
        2 px is SExtractor's default.conv; Bertin & Arnouts, A&AS 117 (1996) 393)."""
        img = img.astype(np.float32)
        if self.kernel is None:
            return img
        # zeros beyond the frame, as over excluded pixels: a reflected border would count
        # the edge's noise twice and raise false detections there
        return cv2.sepFilter2D(img, -1, self.kernel, self.kernel, borderType=cv2.BORDER_CONSTANT)

    def detect(self, resid: np.ndarray, region: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The matched-filtered residual over ``region``, its pixels above k sigma, and
        sigma: the larger of the background frames' and this frame's own (the MAD of its
        filtered residual, as a source extractor estimates the background rms from the
        image itself; it holds where the background frames carry no noise, e.g. copies)."""
        filt = self.filter(np.where(region, resid, np.float32(0)))
        noise = max(self.sigma_f, mad_sigma(filt[region]))
        return filt, (filt > self.k * noise) & region, noise

    def _track(self, resid: np.ndarray) -> CarrierBlob | None:
        """The component of each pre-launch frame with the largest summed signal, its hot
        core fitted at constant velocity."""
        seen = []  # (frame, hot-core centroid, mask, summed signal, peak)
        for j, r in enumerate(resid):
            above = self.detect(r, self.valid)[1]
            n, labels = cv2.connectedComponents(above.astype(np.uint8), connectivity=8)
            if n < 2:
                continue
            sums = np.bincount(labels.ravel(), weights=r.ravel(), minlength=n)[1:]
            blob = labels == 1 + int(np.argmax(sums))
            peak = float(r[blob].max())
            v, u = np.nonzero(blob & (r >= self.seg.carrier_hot * peak))  # the hot core
            w = r[v, u]
            seen.append((j, np.array([u @ w, v @ w]) / w.sum(), blob, float(sums.max()), peak))
        if len(seen) < 2:
            return None
        frames = np.array([s[0] for s in seen], float)
        pos = np.stack([s[1] for s in seen])
        vel, p0 = np.polyfit(frames, pos, 1)
        if np.hypot(*vel) < 0.5:  # not moving: part of the scene, not a carrier
            return None
        best, c0, _, _, peak = max(seen, key=lambda s: s[3])
        h, w = self.valid.shape
        blob = np.zeros((h, w), np.uint8)  # union of the sightings, aligned on c0
        for _, c, b, _, _ in seen:
            shift = np.float32([[1, 0, c0[0] - c[0]], [0, 1, c0[1] - c[1]]])
            blob |= cv2.warpAffine(b.astype(np.uint8), shift, (w, h), flags=cv2.INTER_NEAREST)
        grown = cv2.dilate(blob, _disc(self.seg.carrier_margin_px))
        x, y, bw, bh = cv2.boundingRect(grown)
        template = np.ascontiguousarray(resid[best][y:y + bh, x:x + bw], dtype=np.float32)
        return CarrierBlob(blob=grown, c0=c0, p0=p0, vel=vel, peak=peak, half=max(bw, bh) // 2 + 1,
                       template=template, anchor=c0 - [x, y])

    def carrier_at(self, j: int, resid: np.ndarray) -> tuple[np.ndarray | None, float]:
        """(u, v) of the carrier at frame j (``Track``) and whether it is tracked there
        (1, 0; NaN without a carrier)."""
        if self.track is None:
            return None, np.nan
        return self.track.at(j, resid)

    def exclusion(self, j: int, resid: np.ndarray) -> tuple[np.ndarray, float]:
        """Boolean mask of the carrier (and its plume) at frame j, empty without one, and
        whether it is tracked there."""
        p, tracked = self.carrier_at(j, resid)
        if p is None:
            return np.zeros(self.valid.shape, bool), tracked
        dx, dy = p - self.carrier.c0
        shift = np.float32([[1, 0, dx], [0, 1, dy]])
        h, w = self.valid.shape
        return cv2.warpAffine(self.carrier.blob, shift, (w, h), flags=cv2.INTER_NEAREST) > 0, tracked

    def mask_radius(self, peaks: np.ndarray) -> float:
        """mask_px, or auto: MASK_SPACINGS median distances from a detection to the next
        (in a Poisson scatter an empty disc that wide is rarer than 1 in 500 places)."""
        if self.seg.mask_px != "auto":
            return float(self.seg.mask_px)
        if len(peaks) < 2:
            return 1.0
        return max(1.0, MASK_SPACINGS * float(np.median(cKDTree(peaks).query(peaks, k=2)[0][:, 1])))

    def segment(self, frame: np.ndarray, j: int, exclude: np.ndarray | None = None,
                mask_px: float | None = None) -> Cut:
        """The cloud in frame j; ``exclude`` adds pixels to ignore (another segmenter's
        carrier, when the same camera's rendering is measured); ``mask_px`` replaces the
        mask radius (another frame's, so that two masks are closed alike)."""
        resid = (frame - self.background).astype(np.float32)
        excluded, tracked = self.exclusion(j, resid)
        if exclude is not None:
            excluded |= exclude
        region = self.valid & ~excluded
        filt, above, noise = self.detect(resid, region)
        local = cv2.dilate(np.where(region, resid, np.float32(0)), _disc(self.reach))  # brightest nearby
        top = above & (filt >= cv2.dilate(filt, _disc(1)))  # local maxima of the filtered frame
        pixels = above & ((resid >= self.seg.edge * local) | top)
        n, _, _, centroids = cv2.connectedComponentsWithStats(top.astype(np.uint8), connectivity=8)
        peaks = centroids[1:] + 0.5  # pixel centres; one detection per plateau
        r = self.mask_radius(peaks) if mask_px is None else mask_px
        mask = close_mask(pixels, r) & region
        return Cut(resid=resid, above=above, pixels=pixels, peaks=peaks, mask=mask, mask_px=r,
                   excluded=excluded, carrier_tracked=tracked, noise=noise,
                   level=self.k * noise * self.per_count)

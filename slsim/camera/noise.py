"""Keyed (counter-based) shot and read noise for the detector chain.

Every random number here is a pure function of a key -- the
``NoiseKey(seed, frame)``, a stream (shot or read noise) and a draw
counter -- and of the pixel's flat index, never of a generator's state
[SALMON2011]. Draw ``j`` of pixel ``i`` in stream ``s`` is output ``i``
of splitmix64 [STEELE2014] started from the 64-bit state

    K(seed, frame, s, j) = h(h(h(h(0, seed), frame), s), j),
    h(x, w) = mix64((x xor w) + gamma),

that is mix64(K + (i + 1) gamma mod 2^64), with splitmix64's golden-ratio
increment gamma and finaliser mix64 (Stafford's "Mix13"). Each
(seed, frame, stream, draw) so starts at its own pseudo-random place in
splitmix64's one sequence of period 2^64, and any two of a frame's
overlap with probability below 2^-30. The Poisson sampler takes the top
52 bits as a uniform on the open interval (0, 1), (m + 1/2) 2^-52.

A pixel's Poisson count therefore depends only on the key, its index and
its own mean: changing one pixel's light leaves every other pixel's noise
bit for bit as it was (common random numbers across runs), and the result
does not depend on how the frame is cut into chunks or threads.
``numpy.random.Generator.poisson`` lacks this: it consumes a variable
number of uniforms per pixel, so one pixel's mean reshuffles the noise of
every pixel after it.

Poisson(lambda), exact up to float64 rounding of the probabilities:

* lambda = 0: 0, masked out at no cost where such pixels are a quarter of
  a chunk or more (dark areas); among brighter pixels one search step;
* 0 < lambda < ``INVERSION_MAX_MEAN`` (20): inversion by sequential
  search from 0 [DEVROYE1986] (Sec III.2, X.3), one uniform (draw 0),
  vectorised over the pixels of a chunk: pixels leave the search as their
  cumulative probability passes their uniform;
* lambda >= 20: Hoermann's transformed rejection with squeeze, PTRS
  [HORMANN1993] (its constants, as in numpy's ``random_poisson_ptrs``),
  two uniforms per try (draws 2r and 2r + 1 for try r); each round runs
  only over the pixels that rejected. The exact acceptance test takes
  log p(k) in Loader's form [LOADER2000], which does not cancel at large
  lambda. PTRS holds for lambda >= 10; 20 is where it becomes the cheaper
  of the two here.

Gaussian read noise: Marsaglia's polar method [MARSAGLIA1964] on pixel
pairs (2m, 2m + 1), in its own stream: try r takes draw r of pair m, its
low and high 32 bits as the two uniforms: exact on that grid, which
reaches 9.3 sigma and coarsens the law only beyond ~7 sigma (P = 3e-12);
and free of sin and cos (numpy's float64 sin and cos are scalar loops and
would cost more than everything else).

Speed: all of this is numpy on chunks of ``CHUNK`` pixels whose scratch
arrays stay in each thread's cache (``_Workspace``). ``threads`` worker
threads (default up to 2) share the chunks, then ``THREADED_CHUNK``
pixels long so that numpy's calls, which release the GIL, outlast the
hand-overs of the GIL between them. Every pixel's numbers come from the
same element-wise operations wherever it falls, so the bytes out do not
depend on the thread count or the chunking.

Full citations: REFERENCES.md.
"""

from __future__ import annotations

import math
import os
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["CHUNK", "INVERSION_MAX_MEAN", "MAX_MEAN", "NoiseKey", "PixelNoiseKey", "READ_STREAM", "SHOT_STREAM", "THREADED_CHUNK",
           "THREADS", "bits", "log_poisson_pmf", "normal", "poisson", "uniform"]

_M64 = (1 << 64) - 1
_GAMMA = 0x9E3779B97F4A7C15
_MIX1, _MIX2 = 0xBF58476D1CE4E5B9, 0x94D049BB133111EB

#: Streams of a key: shot noise and read noise draw independent numbers.
SHOT_STREAM, READ_STREAM = 1, 2
#: Means below this are drawn by inversion, at or above by PTRS.
INVERSION_MAX_MEAN = 20.0
#: The largest mean accepted: counts stay exact integers in float64.
MAX_MEAN = 1e15
#: Pixels (read noise: pixel pairs) per chunk on one thread, and on several.
CHUNK = 1 << 15
THREADED_CHUNK = 1 << 17
#: Threads that ``poisson`` and ``normal`` use when not told; None: up to
#: 2, as many as the process may run on.
THREADS: int | None = None

_SEARCH_CAP = 255  # the inversion's last step: P(X >= 255 | lambda < 20) < 1e-150
_TAIL = 1024  # a chunk's search hands its last pixels on to one search over the frame
_MAX_TRIES = 1000  # rejection rounds; P(a pixel rejects 1000 times) < 0.5^1000


@dataclass(frozen=True)
class NoiseKey:
    """The key of one frame's noise: the run's ``seed`` and the ``frame``
    (integers in [0, 2^64)). Pass it to ``expose`` in place of a numpy
    Generator for keyed shot and read noise.

    ``first_pixel`` is the flat index, in the whole frame, of the first
    pixel of the array the key draws for (0: the array is the frame). A
    band of whole rows ``frame[y0:y1]`` keyed with ``first_pixel = y0 *
    width`` draws exactly the numbers those rows get in the whole frame:
    output i + n of splitmix64 started at K is output i of the one started
    at K + n gamma, so the offset moves the start, not the pixels. It must
    be even (the read noise draws for pixel pairs)."""

    seed: int
    frame: int = 0
    first_pixel: int = 0

    def at(self, pixels) -> "PixelNoiseKey":
        """This key for an array whose element i is frame pixel
        ``pixels[i]`` (see :class:`PixelNoiseKey`)."""
        return PixelNoiseKey(self.seed, self.frame, self.first_pixel, np.asarray(pixels, np.int64))

    def __post_init__(self):
        if self.first_pixel % 2:
            raise ValueError(f"NoiseKey.first_pixel must be even (got {self.first_pixel!r})")
        for name in ("seed", "frame", "first_pixel"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= int(v) <= _M64:
                raise ValueError(f"NoiseKey.{name} must be an integer in [0, 2^64) (got {v!r})")
            object.__setattr__(self, name, int(v))


@dataclass(frozen=True, eq=False)
class PixelNoiseKey(NoiseKey):
    """A key for an array of chosen frame pixels: element i draws what
    pixel ``pixels[i]`` (its flat index in the frame) draws in the whole
    frame, so pixels may come in any order, and repeat (the same pixel at
    several exposures levels -- a laser power sweep -- draws the same
    numbers, as common random numbers should). For the read noise, drawn
    per pixel pair, the elements must come in whole pairs: (2m, 2m + 1) at
    element positions (2j, 2j + 1)."""

    pixels: np.ndarray = None

    def __post_init__(self):
        super().__post_init__()
        p = np.asarray(self.pixels)
        if p.ndim != 1 or (p.size and p.min() < 0):
            raise ValueError("PixelNoiseKey.pixels must be flat pixel indices >= 0")


def _mix64(z: int) -> int:
    z = ((z ^ (z >> 30)) * _MIX1) & _M64
    z = ((z ^ (z >> 27)) * _MIX2) & _M64
    return z ^ (z >> 31)


@lru_cache(maxsize=4096)
def _draw_state(seed: int, frame: int, stream: int, draw: int) -> int:
    """splitmix64's start K(seed, frame, stream, draw) (module doc)."""
    h = 0
    for w in (seed, frame, stream, draw):
        h = _mix64(((h ^ w) + _GAMMA) & _M64)
    return h


class _States:
    """splitmix64 starts of one key and stream, by draw."""

    def __init__(self, key: NoiseKey, stream: int, per_draw: int = 1):
        if not isinstance(key, NoiseKey):
            raise TypeError(f"key must be a NoiseKey (got {type(key).__name__})")
        self.key, self.stream = key, int(stream)
        #: The start's shift for ``key.first_pixel``: draws are per pixel
        #: (``per_draw`` 1) or per pixel pair (2).
        self.shift = (key.first_pixel // per_draw) * _GAMMA
        #: A ``PixelNoiseKey``'s key index of each element (pixel or pair).
        self.keymap = None
        pixels = getattr(key, "pixels", None)
        if pixels is not None:
            if per_draw == 2:
                if pixels.size % 2 or np.any(pixels[0::2] % 2) or np.any(pixels[1::2] != pixels[0::2] + 1):
                    raise ValueError("PixelNoiseKey: read noise needs whole pixel pairs (2m, 2m + 1) in order")
                pixels = pixels[0::2] // 2
            self.keymap = np.ascontiguousarray(pixels, dtype=np.uint64)

    def index(self, index: np.ndarray | None, start: int, m: int) -> np.ndarray | None:
        """The key indices of elements ``index`` (None: ``start ..
        start + m - 1``): themselves, or through a ``PixelNoiseKey``'s map."""
        if self.keymap is None:
            return index
        return self.keymap[start:start + m] if index is None else self.keymap.take(index.view(np.int64))

    def __getitem__(self, draw: int) -> int:
        return (_draw_state(self.key.seed, self.key.frame, self.stream, draw) + self.shift) & _M64


# --------------------------------------------------------------------------- uniforms
_IOTA_G = np.arange(1, THREADED_CHUNK + 1, dtype=np.uint64) * np.uint64(_GAMMA)  # (i + 1) gamma mod 2^64
_ONE_BITS = np.uint64(0x3FF0000000000000)
_SHIFTS = {s: np.uint64(s) for s in (12, 27, 30, 31)}
_GAMMA_U, _MIX1_U, _MIX2_U = np.uint64(_GAMMA), np.uint64(_MIX1), np.uint64(_MIX2)


def _bits(states: tuple[int, ...], index: np.ndarray | None, start: int, m: int, out: np.ndarray,
          tmp: np.ndarray) -> np.ndarray:
    """64-bit outputs, one row per splitmix64 start in ``states``: outputs
    ``index`` (uint64; None: ``start .. start + m - 1``) of splitmix64
    started there, in ``out[:d, :m]`` (any 8-byte dtype, d = len(states))
    with ``tmp[:d, :m]`` (uint64) as scratch; the rows go through each
    numpy call together."""
    d = len(states)
    z = out[:d, :m].view(np.uint64)
    t = tmp[:d, :m]
    if index is None:
        np.add(_IOTA_G[:m], np.array([(s + start * _GAMMA) & _M64 for s in states], np.uint64)[:, None], out=z)
    else:
        np.multiply(index, _GAMMA_U, out=z)
        z += np.array([(s + _GAMMA) & _M64 for s in states], np.uint64)[:, None]
    np.right_shift(z, _SHIFTS[30], out=t)
    z ^= t
    z *= _MIX1_U
    np.right_shift(z, _SHIFTS[27], out=t)
    z ^= t
    z *= _MIX2_U
    np.right_shift(z, _SHIFTS[31], out=t)
    z ^= t
    return z


def _uniforms(states: tuple[int, ...], index: np.ndarray | None, start: int, m: int, out: np.ndarray,
              tmp: np.ndarray) -> np.ndarray:
    """``_bits``' top 52 bits as uniforms on (0, 1), (j + 1/2) 2^-52, in
    ``out[:d, :m]`` (float64)."""
    z = _bits(states, index, start, m, out, tmp)
    z >>= _SHIFTS[12]
    z |= _ONE_BITS
    u = z.view(np.float64)  # [1, 2) in steps of 2^-52
    u -= 1.0 - 2.0**-53  # exact
    return u


def bits(key: NoiseKey, stream: int, draw: int, index) -> np.ndarray:
    """The 64-bit outputs (uint64) of draw ``draw`` of ``stream`` at flat
    indices ``index`` (integers >= 0; pixels, or pixel pairs for the read
    noise): the numbers the samplers start from."""
    st = _States(key, stream, per_draw=2 if stream == READ_STREAM else 1)
    idx = np.asarray(index, dtype=np.int64)
    if idx.size and idx.min() < 0:
        raise ValueError("indices must be >= 0")
    flat = np.ascontiguousarray(idx.ravel())
    state = st[int(draw)]
    out = np.empty((1, flat.size), np.uint64)
    return _bits((state,), flat.view(np.uint64), 0, flat.size, out, np.empty_like(out))[0].reshape(idx.shape)


def uniform(key: NoiseKey, stream: int, draw: int, index) -> np.ndarray:
    """The uniforms on (0, 1) of draw ``draw`` of ``stream`` at flat pixel
    indices ``index`` that the Poisson sampler uses: the top 52 bits of
    ``bits``, (j + 1/2) 2^-52."""
    return ((bits(key, stream, draw, index) >> np.uint64(12)).astype(np.float64) + 0.5) * 2.0**-52


# --------------------------------------------------------------------------- chunks and threads
def _rows(n: int, size: int, dtype, shift: int) -> np.ndarray:
    """``n`` scratch rows of ``size`` elements whose starts are not a
    multiple of 4 KiB apart: rows that are alias in the L1 cache, and loads
    from one wait behind stores to the other (4K aliasing)."""
    pad = 576 // np.dtype(dtype).itemsize  # nine cache lines
    return np.empty((n, size + pad + shift), dtype)[:, shift:shift + size]


class _Workspace:
    """One thread's scratch arrays for chunks of up to ``size`` elements.
    A fresh numpy array of a chunk's size comes from mmap and costs a page
    fault per 4 KiB, more than the arithmetic done on it, so the loops
    write into these."""

    def __init__(self, size: int):
        self.size = size
        self.f = _rows(10, size, np.float64, 0)
        self.u = _rows(2, size, np.uint64, 24)
        self.i = _rows(2, size, np.int64, 48)
        self.b = _rows(2, size, bool, 256)
        self.c = _rows(3, size, np.uint8, 1024)
        self.p = np.empty((size, 2))
        self.q = np.empty((size + 40, 2))[24:]


_LOCAL = threading.local()


def _ws(m: int) -> _Workspace:
    """This thread's workspace, for ``m`` elements."""
    ws = getattr(_LOCAL, "ws", None)
    if ws is None or ws.size < m:
        ws = _LOCAL.ws = _Workspace(CHUNK if m <= CHUNK else THREADED_CHUNK)
    return ws


_POOLS: dict[int, ThreadPoolExecutor] = {}
_POOL_LOCK = threading.Lock()


def _forget_pools() -> None:
    """In a forked child the pools' threads are gone: start afresh."""
    global _POOL_LOCK
    _POOLS.clear()
    _POOL_LOCK = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pools)


def _threads(threads: int | None) -> int:
    if threads is None:
        threads = THREADS
    if threads is None:
        try:
            cpus = len(os.sched_getaffinity(0))
        except AttributeError:  # not Linux
            cpus = os.cpu_count() or 1
        return max(1, min(2, cpus))
    if int(threads) < 1:
        raise ValueError(f"threads must be >= 1 (got {threads})")
    return int(threads)


def _map(fn, n: int, threads: int) -> list:
    """``fn(start, stop)`` on the chunks of ``range(n)``, in order, on
    ``threads`` threads."""
    size = CHUNK if threads == 1 else THREADED_CHUNK
    spans = [(s, min(s + size, n)) for s in range(0, n, size)]
    if threads == 1 or len(spans) <= 1:
        return [fn(s, e) for s, e in spans]
    with _POOL_LOCK:
        pool = _POOLS.get(threads)
        if pool is None:
            pool = _POOLS[threads] = ThreadPoolExecutor(threads, thread_name_prefix="slsim-noise")
    return list(pool.map(lambda span: fn(*span), spans))


def _concat(parts: list[tuple]) -> tuple:
    """Concatenate tuples of arrays field by field."""
    return tuple(np.concatenate(field) for field in zip(*parts))


def _result(shape: tuple[int, ...], out: np.ndarray | None) -> np.ndarray:
    if out is None:
        return np.empty(shape)
    if out.shape != shape or out.dtype != np.float64 or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous float64 array of shape {shape}")
    return out


# --------------------------------------------------------------------------- Poisson
def poisson(mean, key: NoiseKey, stream: int = SHOT_STREAM, threads: int | None = None,
            out: np.ndarray | None = None) -> np.ndarray:
    """Poisson counts with per-pixel ``mean`` (finite, 0 <= mean <=
    ``MAX_MEAN``), keyed by ``key``, ``stream`` and each pixel's flat
    (C-order) index: a float64 array of whole numbers of ``mean``'s shape,
    ``out`` if given (it may be ``mean`` itself).

    Pixel i's count depends only on (key, stream, i, mean[i]) (module
    doc), not on ``threads`` (default ``THREADS``)."""
    lam = np.ascontiguousarray(mean, dtype=np.float64)
    res = _result(lam.shape, out)
    flat, o = lam.reshape(-1), res.reshape(-1)
    st, threads = _States(key, stream), _threads(threads)
    firsts = _map(lambda s, e: _poisson_first(flat[s:e], o[s:e], s, st), flat.size, threads)
    tails = [t for t, _ in firsts if t is not None]
    if tails:
        _search_tail(o, *_concat(tails))
    pending = [p for _, p in firsts if p is not None]
    if pending:
        idx, lam_p = _concat(pending)
        for r in range(2, _MAX_TRIES):
            if not idx.size:
                break
            rest = _map(lambda s, e: _ptrs_round(r, idx[s:e], lam_p[s:e], o, st), idx.size, threads)
            idx, lam_p = _concat(rest)
        else:
            raise RuntimeError(f"PTRS did not accept in {_MAX_TRIES} tries")  # a bug, not chance
    return res


def _poisson_first(mean: np.ndarray, out: np.ndarray, start: int, st: _States):
    """One chunk, pixels ``start ..``: zeros, the inversion search until
    few pixels still search, PTRS's first two tries. Returns what is left:
    the search's state (flat indices, lambda, u, p, F, k) and PTRS's twice
    rejected pixels (flat indices, lambda), or None for each."""
    ws = _ws(mean.size)
    lam = ws.f[0, :mean.size]
    np.copyto(lam, mean)  # ``out`` may be ``mean``
    lo, hi = lam.min(), lam.max()
    if not (lo >= 0 and hi <= MAX_MEAN):
        bad = lam[~((lam >= 0) & (lam <= MAX_MEAN))][0]
        raise ValueError(f"a Poisson mean must be a finite number in [0, {MAX_MEAN:g}] (got {bad!r})")
    if hi == 0:
        out[:] = 0.0
        return None, None
    if lo >= INVERSION_MAX_MEAN:
        return None, _ptrs_first(lam, None, start, out, st, ws)
    if lo > 0 and hi < INVERSION_MAX_MEAN:
        return _search_first(lam, None, start, out, st, ws), None
    # Mixed: PTRS on the bright pixels; the search on the rest of the chunk
    # (bright ones at lambda = 0 there, finishing at once and overwritten),
    # or on the faint ones alone where many means are 0.
    large = np.flatnonzero(lam >= INVERSION_MAX_MEAN) if hi >= INVERSION_MAX_MEAN else None
    lam_large = None if large is None else lam.take(large)
    if large is not None:
        lam[large] = 0.0
    if np.count_nonzero(lam) > 0.75 * lam.size:
        tail = _search_first(lam, None, start, out, st, ws)
    else:
        small = np.flatnonzero(lam)
        out[:] = 0.0  # lambda = 0: no draw
        tail = _search_first(lam.take(small), small, start, out, st, ws) if small.size else None
    pending = None if large is None else _ptrs_first(lam_large, large, start, out, st, ws)
    return tail, pending


def _search_first(lam, pos, start, out, st, ws):
    """Inversion by sequential search [DEVROYE1986] on a chunk's pixels
    ``pos`` (None: all): the least k with u <= F(k) = sum_{j<=k} p(j),
    p(0) = e^-lambda, p(j) = p(j - 1) lambda / j, u draw 0. The pixels
    still searching share the step j, so the loop runs over arrays; a pixel
    whose F has passed its u stays passed, so the searching set is
    compressed only now and then. Writes the counts found and returns the
    state of the last (at most ``_TAIL``) pixels still searching."""
    m = lam.size
    f = ws.f
    index = None if pos is None else (pos + start).view(np.uint64)
    u = _uniforms((st[0],), st.index(index, start, m), start, m, f[1:2], ws.u)[0]
    p = np.negative(lam, out=f[2, :m])
    np.exp(p, out=p)
    cdf = f[3, :m]
    np.copyto(cdf, p)
    k = ws.c[0, :m]  # uint8: here the search stops before _SEARCH_CAP = 255
    k.fill(0)
    on = np.greater(u, cdf, out=ws.b[0, :m])
    at = pos  # positions in ``out`` (None: all, in order)
    j, flip = 0, False
    while True:
        n_on = np.count_nonzero(on)
        if n_on <= _TAIL or j == _SEARCH_CAP - 1:
            break
        if n_on < 0.25 * on.size:  # compress into the other set of rows
            _put(out, at, k)
            keep = np.flatnonzero(on)
            rows, crow, irow = ((9, 1, 2, 3), 1, 1) if flip else ((5, 6, 7, 8), 2, 0)
            lam, u, p, cdf = (np.take(a, keep, out=f[row, :n_on], mode="clip")
                              for a, row in zip((lam, u, p, cdf), rows))
            k = np.take(k, keep, out=ws.c[crow, :n_on], mode="clip")
            if at is None:
                at = ws.i[irow, :n_on]
                at[:] = keep
            else:
                at = np.take(at, keep, out=ws.i[irow, :n_on], mode="clip")
            on = ws.b[0, :n_on]
            on.fill(True)
            flip = not flip
        j += 1
        p *= lam
        p *= 1.0 / j
        cdf += p
        k += on.view(np.uint8)
        np.greater(u, cdf, out=on)
    _put(out, at, k)
    if not n_on:
        return None
    keep = np.flatnonzero(on)
    return (((keep if at is None else at.take(keep)) + start).view(np.uint64), lam.take(keep), u.take(keep),
            p.take(keep), cdf.take(keep), k.take(keep).astype(np.float64))


def _put(out: np.ndarray, at: np.ndarray | None, values: np.ndarray) -> None:
    """``out[at] = values`` (``at`` None: all of ``out``)."""
    if at is None:
        out[:] = values
    else:
        out[at] = values


def _search_tail(out, index, lam, u, p, cdf, k) -> None:
    """Go on with the pixels still searching, over the whole frame, each
    at its own step k, by ``_search_first``'s operations (1 / k as its
    1 / j), so that a pixel's count does not depend on where it finishes.
    Stops at k = ``_SEARCH_CAP`` (reached only where rounding leaves F(inf)
    below u: P < 1e-15)."""
    at = index.view(np.int64)
    while at.size:
        k += 1.0
        p *= lam
        p *= 1.0 / k
        cdf += p
        on = (u > cdf) & (k < _SEARCH_CAP)
        done = np.flatnonzero(~on)
        out[at.take(done)] = k.take(done)
        keep = np.flatnonzero(on)
        at, lam, u, p, cdf, k = (a.take(keep) for a in (at, lam, u, p, cdf, k))


def _ptrs_first(lam, pos, start, out, st, ws):
    """PTRS's first two tries on a chunk's pixels ``pos`` (None: all), the
    second on the pixels that rejected while their counts' memory is at
    hand: writes the counts (the rejected are drawn again), returns the
    pixels that rejected twice (flat indices, lambda)."""
    index = None if pos is None else (pos + start).view(np.uint64)
    k, rej = _ptrs_try(0, index, start, lam, st, ws)
    _put(out, pos, k)
    if not rej.size:
        return None
    at = rej if pos is None else pos.take(rej)  # in ``out``
    index, lam = (at + start).view(np.uint64), lam.take(rej)
    k, rej = _ptrs_try(1, index, 0, lam, st, ws)
    out[at] = k
    return index.take(rej), lam.take(rej)


def _ptrs_round(r: int, index: np.ndarray, lam: np.ndarray, out: np.ndarray, st: _States):
    """PTRS's try ``r`` on the pixels ``index``: writes the counts (the
    rejected are drawn again), returns the rejected (flat indices, lambda)."""
    k, rej = _ptrs_try(r, index, 0, lam, st, _ws(lam.size))
    out[index.view(np.int64)] = k
    return index.take(rej), lam.take(rej)


_NO_INDEX = np.empty(0, np.int64)


def _ptrs_try(r: int, index, start: int, lam: np.ndarray, st: _States, ws: _Workspace):
    """Try ``r`` of PTRS [HORMANN1993] (lambda >= 10), draws 2r (U) and
    2r + 1 (V):

        U ~ U(-1/2, 1/2), V ~ U(0, 1), us = 1/2 - |U|,
        b = 0.931 + 2.53 sqrt(lambda), a = -0.059 + 0.02483 b,
        k = floor((2a / us + b) U + lambda + 0.43);
        accept if us >= 0.07 and V <= v_r = 0.9277 - 3.6224 / (b - 2);
        else reject if k < 0 or (us < 0.013 and V > us);
        else accept if log(V alpha / (a / us^2 + b)) <= log p(k; lambda),
        alpha = 1.1239 + 1.1328 / (b - 3.4).

    Returns k (a view of ``ws``) and the positions of the rejected."""
    m = lam.size
    f = ws.f
    U, V = _uniforms((st[2 * r], st[2 * r + 1]), st.index(index, start, m), start, m, f[1:3], ws.u)
    U -= 0.5
    us = np.abs(U, out=f[3, :m])
    np.subtract(0.5, us, out=us)
    b = np.sqrt(lam, out=f[4, :m])
    b *= 2.53
    b += 0.931
    k = np.multiply(b, 2 * 0.02483, out=f[5, :m])
    k -= 2 * 0.059  # 2a, exactly
    k /= us
    k += b
    k *= U
    k += lam
    k += 0.43
    np.floor(k, out=k)
    # V <= v_r as (0.9277 - V)(b - 2) >= 3.6224: b > 2 at lambda >= 10
    vr = np.subtract(0.9277, V, out=f[6, :m])
    t = np.subtract(b, 2.0, out=f[7, :m])
    vr *= t
    ok = np.greater_equal(vr, 3.6224, out=ws.b[0, :m])
    ok &= np.greater_equal(us, 0.07, out=ws.b[1, :m])
    if np.count_nonzero(ok) == m:
        return k, _NO_INDEX
    # The squeeze missed: the exact test.
    slow = np.flatnonzero(np.logical_not(ok, out=ws.b[1, :m]))
    ks, uss, vs = k.take(slow), us.take(slow), V.take(slow)
    accept = uss >= 0.013
    accept |= vs <= uss
    accept &= ks >= 0
    c = np.flatnonzero(accept)
    if c.size:
        at = slow.take(c)
        bc, uc = b.take(at), uss.take(c)
        alpha = bc - 3.4
        np.divide(1.1328, alpha, out=alpha)
        alpha += 1.1239
        hat = bc * 0.02483
        hat -= 0.059  # a
        uc *= uc
        hat /= uc
        hat += bc
        lhs = vs.take(c)
        lhs *= alpha
        lhs /= hat
        np.log(lhs, out=lhs)
        accept[c] = lhs <= _log_pmf(ks.take(c), lam.take(at), alpha, hat, uc, bc)
    return k, slow.take(np.flatnonzero(np.logical_not(accept, out=accept)))


def _stirlerr_exact(k: int) -> float:
    return math.lgamma(k + 1) - (k + 0.5) * math.log(k) + k - 0.5 * math.log(2 * math.pi)


_STIRLERR = np.array([0.0] + [_stirlerr_exact(k) for k in range(1, 16)])
_HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


def log_poisson_pmf(k, lam) -> np.ndarray:
    """log p(k; lambda) for whole numbers k >= 0 and lambda > 0, as

        log p = -bd0(k, lambda) - log(2 pi k) / 2 - stirlerr(k)   (k >= 1),

    bd0 = k log(k / lambda) + lambda - k = lambda phi((k - lambda) / lambda),
    phi(x) = (1 + x) log1p(x) - x, stirlerr(k) = log k! - (k + 1/2) log k +
    k - log(2 pi) / 2 from a table below 16, else 1/(12k) - 1/(360k^3) +
    1/(1260k^5) - 1/(1680k^7) [LOADER2000]; log p(0) = -lambda. Terms of
    size k log k never meet, so the error stays a few eps |k - lambda| +
    eps |log p| (absolute) at any lambda, where -lambda + k log lambda -
    log k! loses ~eps k log k."""
    k, lam = np.broadcast_arrays(np.asarray(k, np.float64), np.asarray(lam, np.float64))
    shape = k.shape
    k, lam = np.ascontiguousarray(k).ravel(), np.ascontiguousarray(lam).ravel()
    if not k.size:
        return np.empty(shape)
    return _log_pmf(k, lam, *(np.empty(k.size) for _ in range(4))).reshape(shape)


def _log_pmf(k, lam, out, x, bd0, st):
    """``log_poisson_pmf`` (k, lambda non-empty) into ``out`` with scratch
    ``x, bd0, st``."""
    kk = np.maximum(k, 1.0)
    np.subtract(kk, lam, out=x)
    x /= lam
    np.log1p(x, out=out)
    np.add(x, 1.0, out=bd0)
    bd0 *= out
    bd0 -= x
    bd0 *= lam
    inv = np.divide(1.0, kk, out=out)
    inv2 = np.multiply(inv, inv, out=x)
    np.multiply(inv2, -1 / 1680, out=st)
    st += 1 / 1260
    st *= inv2
    np.subtract(1 / 360, st, out=st)
    st *= inv2
    np.subtract(1 / 12, st, out=st)
    st *= inv
    if kk.min() < 16:
        small = np.flatnonzero(kk < 16)
        st[small] = _STIRLERR[kk.take(small).astype(np.intp)]
    np.log(kk, out=out)
    out *= -0.5
    out -= bd0
    out -= _HALF_LOG_2PI
    out -= st
    if k.min() == 0:
        zero = np.flatnonzero(k == 0)
        out[zero] = -lam.take(zero)
    return out


# --------------------------------------------------------------------------- Gaussian
def normal(shape, key: NoiseKey, sigma: float = 1.0, stream: int = READ_STREAM, threads: int | None = None,
           out: np.ndarray | None = None) -> np.ndarray:
    """N(0, sigma^2) numbers of ``shape`` (in ``out`` if given), keyed by
    ``key``, ``stream`` and the flat pixel index: Marsaglia's polar method
    [MARSAGLIA1964] on the pixel pairs (2m, 2m + 1), try r from draw r of
    pair m (``_polar_try``). The numbers do not depend on ``threads``."""
    shape = (int(shape),) if np.ndim(shape) == 0 else tuple(int(d) for d in shape)
    sigma = float(sigma)
    n = math.prod(shape)
    pairs = (n + 1) // 2
    res = _result(shape, out)
    buf = res.reshape(-1) if n % 2 == 0 else np.empty(2 * pairs)
    b2 = buf.reshape(pairs, 2)
    st, threads = _States(key, stream, per_draw=2), _threads(threads)
    firsts = _map(lambda s, e: _polar_first(s, e - s, b2, sigma, st), pairs, threads)
    if firsts:
        (idx,) = _concat(firsts)
        for r in range(2, _MAX_TRIES):
            if not idx.size:
                break
            rest = _map(lambda s, e: _polar_round(r, idx[s:e], b2, sigma, st), idx.size, threads)
            (idx,) = _concat(rest)
        else:
            raise RuntimeError(f"polar method did not accept in {_MAX_TRIES} tries")  # a bug, not chance
    if n % 2:
        res.reshape(-1)[:] = buf[:n]
    return res


def _polar_first(start: int, m: int, b2: np.ndarray, sigma: float, st: _States):
    """Tries 0 and 1 on pairs ``start .. start + m - 1``, 1 on those that
    rejected while their memory is at hand: writes every pair (the rejected
    are drawn again), returns the pairs that rejected twice."""
    ws = _ws(m)
    ok = _polar_try(0, None, start, m, sigma, st, ws, b2[start:start + m])
    rej = np.flatnonzero(np.logical_not(ok, out=ok))
    if not rej.size:
        return (rej.view(np.uint64),)
    return _polar_round(1, (rej + start).view(np.uint64), b2, sigma, st)


def _polar_round(r: int, index: np.ndarray, b2: np.ndarray, sigma: float, st: _States):
    """Try ``r`` on the pairs ``index``: as ``_polar_first``."""
    ws = _ws(index.size)
    xy = ws.p[:index.size]
    ok = _polar_try(r, index, 0, index.size, sigma, st, ws, xy)
    b2[index.view(np.int64)] = xy
    return (index.take(np.flatnonzero(np.logical_not(ok, out=ok))),)


_LITTLE = sys.byteorder == "little"


def _polar_try(r: int, index, start: int, m: int, sigma: float, st: _States, ws: _Workspace,
               xy: np.ndarray) -> np.ndarray:
    """Try ``r`` of the polar method on pairs ``index`` (None: ``start ..
    start + m - 1``), from draw r of each pair: x from the low and y from
    the high 32 bits, as odd multiples of 2^-32 on (-1, 1); accept 0 < s =
    x^2 + y^2 < 1 and give sigma x sqrt(-2 ln s / s), sigma y sqrt(-2 ln s
    / s) in ``xy`` (m, 2). On the 32-bit grid |z| <= sqrt(-2 ln 2^-63) =
    9.3, and the grid is finer than the law out to ~7 sigma (P(|z| > 7) =
    3e-12). Returns the accepted (a view of ``ws``)."""
    z = _bits((st[r],), st.index(index, start, m), start, m, ws.u[0:1], ws.u[1:2])[0]
    w = z.view(np.int32).reshape(m, 2)  # (low, high) words, little-endian
    if not _LITTLE:
        w = w[:, ::-1]
    np.add(w, 0.5, out=xy)
    xy *= 2.0**-31
    sq = np.multiply(xy, xy, out=ws.q[:m])
    s = np.add(sq[:, 0], sq[:, 1], out=ws.f[3, :m])
    ok = np.less(s, 1.0, out=ws.b[0, :m])
    g = np.log(s, out=ws.f[4, :m])
    g *= -2.0
    g /= s
    np.abs(g, out=g)  # s >= 1 (rejected) would take the root of a negative number
    np.sqrt(g, out=g)
    g *= sigma
    xy *= g[:, None]
    return ok

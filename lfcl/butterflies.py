"""Composite radix-R butterflies generated as OpenCL C, for Stockham passes of larger radix.

Each Stockham pass reads and writes the whole array once, so on a memory-bound device fewer,
larger passes are faster if the butterfly's registers still fit (or spill to L1 cache): a
length of 256 as 16 x 16 is two passes instead of 8 x 8 x 4's three.  ``kernels/fft_common.cl``
has hand-written butterflies for radices 2, 3, 4, 5, 8 (and the composites 12 and 15); this
module writes ``BF<R>(s)`` for a composite R = R1 x R2 as straight-line code on the named
registers ``v0r, v0i, ...`` the passes use (the Cooley-Tukey split x[R2 n1 + n2]: DFTs of
length R1 over n1, twiddles W_R^(n2 k1), DFTs of length R2 over n2, then a renaming so that
v<k> holds X[k]), recursing where a factor is itself composite, with twiddles as float64
literals (17 significant digits) and ``REP<R>`` for the loads and stores.

``s`` is the macro's sign argument: -1 forward, +1 inverse.
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["GENERATED_RADICES", "butterfly_defines", "split"]

#: radices fft_common.cl writes by hand (1: the fusions alone)
HAND_WRITTEN = (1, 2, 3, 4, 5, 8, 12, 15)


def _smooth(m: int) -> bool:
    for p in (2, 3, 5):
        while m % p == 0:
            m //= p
    return m == 1


#: composite radices this module generates: every 2^a 3^b 5^c from 6 to 64 not written by hand
GENERATED_RADICES = tuple(r for r in range(6, 65) if r not in HAND_WRITTEN and _smooth(r))


def split(radix: int) -> tuple[int, int]:
    """(R1, R2) with R1 x R2 = radix for the generated butterfly: a base factor 4, 5, 3 or 2
    first (radix-4 DFTs cost no multiplications), the rest recursively."""
    for r1 in (4, 5, 3, 2):
        if radix % r1 == 0 and radix // r1 > 1:
            return r1, radix // r1
    raise ValueError(f"no composite split for radix {radix}")


def _root(e: int, n: int) -> tuple[float, float]:
    """(cos, sin) of 2 pi e / n in float64, exact at the quarter turns."""
    if (4 * e) % n == 0:
        return [(1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)][(4 * e) // n]
    angle = 2.0 * np.pi * e / n
    return float(np.cos(angle)), float(np.sin(angle))


def _literal(x: float) -> str:
    return f"(real_t){float(x)!r}"


class _Writer:
    def __init__(self):
        self.lines: list[str] = []
        self.temps = 0

    def temp(self) -> str:
        self.temps += 1
        return f"q{self.temps}_"

    def emit(self, line: str) -> None:
        self.lines.append(line)

    def dft(self, regs: list[str]) -> None:
        """In-place DFT of the registers (names without the r / i suffix), natural order out."""
        n = len(regs)
        if n == 1:
            return
        if n == 2:
            a, b = regs
            t = self.temp()
            self.emit(f"{{ const real_t {t}r = {a}r, {t}i = {a}i; {a}r = {t}r + {b}r; {a}i = {t}i + {b}i; "
                      f"{b}r = {t}r - {b}r; {b}i = {t}i - {b}i; }}")
            return
        if n in (3, 4, 5):
            args = ", ".join(f"{r}r, {r}i" for r in regs)
            self.emit(f"DFT{n}({args}, s);")
            return
        r1, r2 = split(n)
        # x[r2 n1 + n2]: DFT over n1 for each n2, result k1 in the register of n1
        for n2 in range(r2):
            self.dft([regs[r2 * n1 + n2] for n1 in range(r1)])
        for k1 in range(1, r1):
            for n2 in range(1, r2):
                e = (k1 * n2) % n
                c, si = _root(e, n)
                reg = regs[r2 * k1 + n2]
                self.emit(f"CMUL_INPLACE({reg}r, {reg}i, {_literal(c)}, (s) * {_literal(si)});")
        # DFT over n2 for each k1: X[k1 + r1 k2] lands in the register of (k1, k2) = r2 k1 + k2
        for k1 in range(r1):
            self.dft([regs[r2 * k1 + n2] for n2 in range(r2)])
        # rename: regs[k1 + r1 k2] <- value at regs[r2 k1 + k2]
        source = {k1 + r1 * k2: regs[r2 * k1 + k2] for k1 in range(r1) for k2 in range(r2)}
        moves = [(regs[k], source[k]) for k in range(n) if regs[k] != source[k]]
        if moves:
            saved = {src: self.temp() for _, src in moves}
            self.emit("{ " + " ".join(f"const real_t {t}r = {src}r, {t}i = {src}i;" for src, t in saved.items())
                      + " " + " ".join(f"{dst}r = {saved[src]}r; {dst}i = {saved[src]}i;" for dst, src in moves)
                      + " }")


@functools.cache
def butterfly_defines(radix: int) -> str:
    """``#define REP<R>`` and ``#define BF<R>(s)`` for a generated radix ("" for hand-written ones)."""
    if radix in HAND_WRITTEN:
        return ""
    if radix not in GENERATED_RADICES:
        raise ValueError(f"radix {radix} is neither hand-written nor generated ({GENERATED_RADICES})")
    writer = _Writer()
    writer.dft([f"v{k}" for k in range(radix)])
    rep = " ".join(f"M({t}, a, b)" for t in range(radix))
    body = " \\\n    ".join(writer.lines)
    return f"#define REP{radix}(M, a, b) {rep}\n#define BF{radix}(s) {{ \\\n    {body} \\\n}}\n"

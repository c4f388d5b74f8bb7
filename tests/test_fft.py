"""lfcl's OpenCL FFT against numpy.fft in float64, on the test device (PoCL in CI).

Error bound: a radix-r FFT of length N has relative L2 error ~ c * eps * log2(N) (Higham,
ch. 24; Stockham with twiddles from float64 tables).  We allow 4 eps log2(N H W) where N is
the total transform size, with eps the unit round-off of the precision: float32 at
4096 x 1: 4 * 6e-8 * 12 = 2.9e-6; float64 ~ 1e-14 at that size.
"""

import numpy as np
import pytest

from lfcl.fft import factorize, fft2, ifft2, irfft2, rfft2

cla = pytest.importorskip("pyopencl.array")

SHAPES = [
    (1, 1, 1), (1, 1, 16), (1, 16, 1), (2, 8, 8), (3, 12, 10), (1, 45, 60), (2, 27, 25), (4, 9, 9),
    (1, 5, 3), (64, 16, 32), (7, 6, 15), (1, 4096, 8), (1, 8, 4096), (2, 96, 250), (1, 384, 375),
]
EPS = {np.float32: np.finfo(np.float32).eps / 2, np.float64: np.finfo(np.float64).eps / 2}


def _bound(dtype, shape):
    n = shape[-1] * shape[-2]
    return 4 * EPS[dtype] * max(np.log2(n), 1) + EPS[dtype]


def _rel(a, b):
    return np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300)


@pytest.fixture(scope="module", params=[np.float32, np.float64], ids=["float32", "float64"])
def dtype(request, cl_queue):
    from lfcl.device import has_fp64

    if request.param == np.float64 and not has_fp64(cl_queue.device):
        pytest.skip("device without float64")
    return request.param


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: "x".join(map(str, s)))
def test_real_transforms_match_numpy(cl_queue, dtype, shape):
    rng = np.random.default_rng(sum(shape))
    x = rng.standard_normal(shape)
    xd = cla.to_device(cl_queue, x.astype(dtype))
    spec = rfft2(xd)
    ref = np.fft.rfft2(x)
    assert spec.shape == ref.shape
    assert _rel(spec.get(), ref) < _bound(dtype, shape)
    back = irfft2(cla.to_device(cl_queue, ref.astype(spec.dtype)), shape[-2:])
    assert back.shape == shape
    assert _rel(back.get(), x) < _bound(dtype, shape)


@pytest.mark.parametrize("shape", SHAPES[::2], ids=lambda s: "x".join(map(str, s)))
def test_complex_transforms_match_numpy(cl_queue, dtype, shape):
    rng = np.random.default_rng(7 + sum(shape))
    z = rng.standard_normal(shape) + 1j * rng.standard_normal(shape)
    cdt = np.complex64 if dtype == np.float32 else np.complex128
    zd = cla.to_device(cl_queue, z.astype(cdt))
    assert _rel(fft2(zd).get(), np.fft.fft2(z)) < _bound(dtype, shape)
    assert _rel(ifft2(zd).get(), np.fft.ifft2(z)) < _bound(dtype, shape)


def test_batch_dimensions_are_kept(cl_queue):
    x = np.random.default_rng(1).standard_normal((2, 3, 8, 10)).astype(np.float32)
    spec = rfft2(cla.to_device(cl_queue, x))
    assert spec.shape == (2, 3, 8, 6)
    np.testing.assert_allclose(spec.get(), np.fft.rfft2(x), rtol=1e-5, atol=1e-4)


def test_factorize_prefers_radix_8_merges_12_and_15_and_rejects_other_primes():
    assert factorize(512) == [8, 8, 8]
    assert factorize(600) == [8, 15, 5]  # 15 before 5: measured faster than 8 x 5 x 15
    assert factorize(96) == [8, 12]
    assert factorize(480) == [8, 12, 5]
    assert factorize(90) == [2, 15, 3]
    assert factorize(243) == [3, 3, 3, 3, 3]
    assert factorize(1) == [1]
    with pytest.raises(ValueError, match="2\\^a 3\\^b 5\\^c"):
        factorize(14)


@pytest.mark.parametrize("fused,spatial", [(False, "HW"), (False, "WH"), (True, "HW")],
                         ids=["passes", "passes-t-contiguous", "fused"])
@pytest.mark.parametrize("shape", [(4, 24, 40), (2, 90, 60), (2, 64, 125), (2, 1, 8), (2, 96, 27)],
                         ids=lambda s: "x".join(map(str, s)))
def test_every_kernel_path_of_the_pair_transform(cl_queue, dtype, shape, fused, spatial):
    """The multi-pass (CPU default), its transpose-free variant with spatial planes (W, H)
    (the solver's on CPUs) and the fused local-memory path (GPU default), with fusions."""
    pyopencl = pytest.importorskip("pyopencl")
    from lfcl.fft import PairFFT2D

    b, h, w = shape
    plan = PairFFT2D(cl_queue.context, (h, w), dtype, fused=fused, spatial=spatial)
    assert plan.fused == fused
    rng = np.random.default_rng(3)
    x = rng.standard_normal(shape).astype(dtype)
    filt = rng.standard_normal((w, h)).astype(dtype)

    def spatial_planes(a):  # (b, h, w) as the plan's spatial layout
        return np.ascontiguousarray(a.transpose(0, 2, 1) if spatial == "WH" else a)

    mf = pyopencl.mem_flags
    xd = pyopencl.Buffer(cl_queue.context, mf.READ_WRITE | mf.COPY_HOST_PTR, hostbuf=spatial_planes(x))
    work = pyopencl.Buffer(cl_queue.context, mf.READ_WRITE, x.nbytes)
    out = pyopencl.Buffer(cl_queue.context, mf.READ_WRITE, x.nbytes)
    fb = pyopencl.Buffer(cl_queue.context, mf.READ_ONLY | mf.COPY_HOST_PTR, hostbuf=filt)
    tau = 0.5
    plan.forward(cl_queue, xd, work, b // 2, out=out, tau=tau, store_filter=(fb, 0))
    got = np.empty_like(x)
    pyopencl.enqueue_copy(cl_queue, got, out)
    thr = np.where(np.abs(x) > tau, x, 0).astype(np.float64)
    z = thr[0::2] + 1j * thr[1::2]
    ref = np.fft.fft2(z).transpose(0, 2, 1) * filt  # transposed layout, filtered
    g = got.reshape(b // 2, 2, w, h)
    assert _rel(g[:, 0] + 1j * g[:, 1], ref) < 10 * _bound(dtype, shape)
    # inverse with a load filter returns the planes of ifft2(spectrum * filt) * H W
    spec = pyopencl.Buffer(cl_queue.context, mf.READ_WRITE | mf.COPY_HOST_PTR,
                           hostbuf=np.ascontiguousarray(np.stack([ref.real, ref.imag], 1).astype(dtype)))
    res = plan.inverse(cl_queue, spec, xd, work, b // 2, load_filter=(fb, 0))
    back = np.empty_like(x)
    pyopencl.enqueue_copy(cl_queue, back, res)
    expect = spatial_planes(np.fft.ifft2((ref * filt).transpose(0, 2, 1)) * h * w)
    bb = back.reshape(b // 2, 2, *expect.shape[1:])
    assert _rel(bb[:, 0] + 1j * bb[:, 1], expect) < 10 * _bound(dtype, shape)


def test_pair_transform_spatial_layouts_and_the_fused_path(cl_queue):
    from lfcl.fft import PairFFT2D

    with pytest.raises(ValueError, match="spatial layout must be one of"):
        PairFFT2D(cl_queue.context, (8, 8), np.float32, spatial="TH")
    with pytest.raises(ValueError, match="fused FFT path takes spatial planes"):
        PairFFT2D(cl_queue.context, (8, 8), np.float32, fused=True, spatial="WH")
    assert not PairFFT2D(cl_queue.context, (8, 8), np.float32, spatial="WH").fused


def test_fewest_passes_with_generated_radices():
    assert factorize(256, max_radix=64) == [16, 16]  # two passes, the most even split
    assert factorize(1350, max_radix=64) == [45, 30]
    assert factorize(675, max_radix=32) == [27, 25]
    assert factorize(48, max_radix=64) == [48]
    assert factorize(640, max_radix=16) == [10, 8, 8]
    assert int(np.prod(factorize(2 * 3 * 5 * 64, max_radix=64))) == 1920


# float64 on the shapes with the largest generated radices (64, 48, 45, 32, 30, 27, 25): the
# other shapes' float64 kernels differ from their float32 ones only in type, and each costs a
# cold build of 10-14 s in CI
FLOAT64_COMPOSITES = {((192, 675), 32), ((48, 1350), 64), ((64, 640), 64)}


@pytest.mark.parametrize("shape,max_radix", [((256, 96), 16), ((192, 675), 32), ((48, 1350), 64), ((64, 640), 64),
                                             ((30, 45), 64), ((81, 100), 16)],
                         ids=lambda v: "x".join(map(str, v)) if isinstance(v, tuple) else str(v))
def test_generated_composite_butterflies_match_numpy(cl_queue, dtype, shape, max_radix):
    """Passes of radix 16 ... 64 (generated, lfcl/butterflies.py) in the solver's pair
    transform: forward into the transposed layout and back."""
    import pyopencl as cl

    from lfcl.butterflies import GENERATED_RADICES
    from lfcl.fft import pair_plan

    if dtype == np.float64 and (shape, max_radix) not in FLOAT64_COMPOSITES:
        pytest.skip("float64 runs the shapes with the largest radices (FLOAT64_COMPOSITES)")

    h, w = shape
    ctx = cl_queue.context
    plan = pair_plan(ctx, shape, dtype, max_radix=max_radix)
    assert set(plan.along_t.radices + plan.along_x.radices) & set(GENERATED_RADICES)
    rng = np.random.default_rng(h + w)
    z = rng.standard_normal((2, h, w)) + 1j * rng.standard_normal((2, h, w))
    planar = np.ascontiguousarray(np.stack([z.real, z.imag], axis=1), dtype=dtype)
    mf = cl.mem_flags
    a = cl.Buffer(ctx, mf.READ_WRITE | mf.COPY_HOST_PTR, hostbuf=planar)
    b, c = cl.Buffer(ctx, mf.READ_WRITE, planar.nbytes), cl.Buffer(ctx, mf.READ_WRITE, planar.nbytes)
    spectrum = plan.forward(cl_queue, a, b, 2)
    out = np.empty((2, 2, w, h), dtype)
    cl.enqueue_copy(cl_queue, out, spectrum)
    ref = np.fft.fft2(z)
    assert _rel((out[:, 0] + 1j * out[:, 1]).transpose(0, 2, 1), ref) < _bound(dtype, (h, w))
    other = b if spectrum is a else a
    back = plan.inverse(cl_queue, spectrum, other, c, 2)
    res = np.empty((2, 2, h, w), dtype)
    cl.enqueue_copy(cl_queue, res, back)
    assert _rel((res[:, 0] + 1j * res[:, 1]) / (h * w), z) < _bound(dtype, (h, w))


def test_line_plans_put_radix_8_where_ns_is_1():
    from lfcl.epi import smooth_size
    from lfcl.fft import line_factorize

    assert line_factorize(256, 16) == [8, 32] and line_factorize(192, 16) == [8, 6, 4]  # not 8 x 24
    assert line_factorize(512, 16) == [8, 8, 8] and line_factorize(96, 16) == [8, 12]
    assert line_factorize(90, 16) == factorize(90, 16) and line_factorize(8, 16) == [8]
    assert line_factorize(256, 0) == factorize(256)  # the classic (GPU) plans unchanged
    for n in (n for n in range(16, 1025, 8) if smooth_size(n) == n):
        radices = line_factorize(n, 16)  # no radix 17 ... 31: their fused threshold load was not vectorised on PoCL
        assert radices[0] == 8 and int(np.prod(radices)) == n and not set(radices) & set(range(17, 32)), n


@pytest.mark.parametrize("n,lines", [(8, False), (10, False), (16, False), (40, True), (90, True), (256, True),
                                     (512, False)], ids=lambda v: str(v))
@pytest.mark.parametrize("inverse", [False, True], ids=["fwd", "inv"])
def test_line_passes_match_numpy_with_every_fusion(cl_queue, dtype, n, lines, inverse):
    """A transform along contiguous lines (layout LINES: its passes LINESK, LINES and, with
    Ns = 1, LINES1, kernels/fft.cl) with the threshold or filter load and the filter store or
    accumulate, against numpy; n = 8, 10, 16: one pass, LINES1 both first and last; lines:
    the line plan (line_factorize: 256 = 8 x 32)."""
    import pyopencl as cl

    from lfcl.fft import AxisFFT, pass_layout
    from lfcl.programs import stockham_kernels

    plan = AxisFFT(cl_queue.context, n, dtype, max_radix=16, lines=lines)
    kernels = stockham_kernels(cl_queue.context, dtype, plan.variants(  # one program (one PoCL build)
        inverse, ("PLAIN", "THRESHOLD", "FILTER"), ("PLAIN", "FILTER", "ACCUMULATE"), layout="LINES"))
    layouts = [pass_layout("LINES", ns) for _, ns, _ in plan.ordered_passes("LINES")]
    assert layouts[-1] == "LINES1" and all(lay != "LINES1" for lay in layouts[:-1])
    batch, n_lines = 2, 12
    rng = np.random.default_rng(5)
    x = rng.standard_normal((batch, 2, n_lines, n)).astype(dtype)
    lf = rng.standard_normal((n_lines, n)).astype(dtype)
    sf = rng.standard_normal((n_lines, n)).astype(dtype)
    acc0 = rng.standard_normal(x.shape).astype(dtype)
    mf = cl.mem_flags
    ctx = cl_queue.context

    def buf(a):
        return cl.Buffer(ctx, mf.READ_WRITE | mf.COPY_HOST_PTR, hostbuf=np.ascontiguousarray(a))

    z = x[:, 0].astype(np.float64) + 1j * x[:, 1]

    def dft(v):
        return np.fft.ifft(v, axis=-1) * n if inverse else np.fft.fft(v, axis=-1)

    tau = 0.7
    thr = np.where(np.abs(x) > tau, x, 0).astype(np.float64)
    cases = {
        "threshold": (dict(tau=tau), dft(thr[:, 0] + 1j * thr[:, 1])),
        "load filter, store filter": (dict(load_filter=(buf(lf), 0), store_filter=(buf(sf), 0)),
                                      dft(z * lf) * sf),
        "accumulate": (dict(store_filter=(buf(sf), 0), accumulate=True), acc0[:, 0] + 1j * acc0[:, 1] + dft(z) * sf),
    }
    for name, (kw, expect) in cases.items():
        src, a, b = buf(x), buf(np.zeros_like(x)), buf(np.zeros_like(x))
        final = buf(acc0) if kw.get("accumulate") else buf(np.zeros_like(x))
        plan.run(cl_queue, src, a, b, batch, n_lines, inverse=inverse, final=final, layout="LINES", kernels=kernels,
                 **kw)
        got = np.empty_like(x)
        cl.enqueue_copy(cl_queue, got, final)
        assert _rel(got[:, 0] + 1j * got[:, 1], expect) < 10 * _bound(dtype, (n, n_lines)), name

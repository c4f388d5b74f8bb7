import numpy as np
import pytest

from lfcl.shearlets import build_frame, frame_spectra, kernel_size


def test_reproduces_the_authors_stored_j3_system(shared):
    ref = np.load(shared("reference", "st_63_63_3.npz"))
    frame = build_frame(3)
    # stored ifftshifted (centre at [0, 0]), (kSize, kSize, K)
    dec = np.fft.ifftshift(frame.dec, axes=(1, 2))
    rec = np.fft.ifftshift(frame.rec, axes=(1, 2))
    ref_dec = np.moveaxis(ref["dec"], 2, 0)
    ref_rec = np.moveaxis(ref["rec"], 2, 0)
    assert dec.shape == ref_dec.shape == (18, 63, 63)
    for k in range(18):
        # float32 round-off in the authors' single-precision construction: ~2e-7 relative
        assert np.linalg.norm(dec[k] - ref_dec[k]) <= 1e-6 * np.linalg.norm(ref_dec[k])
        assert np.linalg.norm(rec[k] - ref_rec[k]) <= 1e-6 * np.linalg.norm(ref_rec[k])
    np.testing.assert_allclose(frame.weights, ref["w"].ravel(), rtol=1e-6)


def _centred_spectra(kernels):
    return np.fft.fftshift(np.fft.fft2(np.fft.ifftshift(kernels, axes=(1, 2))), axes=(1, 2))


def _on_line(surface, slope, n):
    """Values of a centred spectrum on the line of an EPI u(x + slope * t): w_t = slope * w_x."""
    vals = []
    for fx in np.linspace(-0.35, 0.35, 29):
        ft = slope * fx
        if abs(ft) <= 0.45:
            vals.append(surface[int(round(ft * n)) + n // 2, int(round(fx * n)) + n // 2])
    return np.array(vals)


@pytest.mark.parametrize("scales", [1, 2, 3, 4, 5, 6])
def test_frame_covers_the_wedge_and_is_nearly_tight(scales):
    frame = build_frame(scales)
    n = kernel_size(scales)
    k = sum(2**j + 1 for j in range(1, scales + 1)) + 1
    assert frame.dec.shape == frame.rec.shape == (k, n, n)
    assert frame.weights.shape == (k,)
    dec = _centred_spectra(frame.dec)
    rec = _centred_spectra(frame.rec)
    # kernels are real and even up to the authors' eps guards (odd part ~1e-8): real spectra
    assert np.abs(dec.imag).max() < 1e-6 * np.abs(dec.real).max()
    dec, rec = dec.real, rec.real
    partition = (dec * rec).sum(0)
    energy = (dec**2).sum(0)
    assert energy.max() < 1.03  # METHOD: about 1.007 for J = 3
    assert partition.max() < 1.0 + 1e-9
    # inside the wedge d in [0, 1] (content moving toward smaller x): ~1
    for slope in (0.1, 0.25, 0.5, 0.75, 0.9):
        assert np.median(_on_line(partition, slope, n)) > 0.99
    # outside, for the multi-scale frames: ~0
    if scales >= 2:
        for slope in (-1.0, 2.0):
            assert np.median(_on_line(partition, slope, n)) < 0.05
    # weights are the l2 norms of the analysis kernels
    np.testing.assert_allclose(frame.weights, np.sqrt((frame.dec**2).sum(axis=(1, 2))), rtol=1e-10)


def test_low_pass_is_last_and_shears_run_from_steep_to_vertical():
    frame = build_frame(2)
    dec = _centred_spectra(frame.dec).real
    n = frame.size
    assert abs(dec[-1][n // 2, n // 2]) > 0.9  # the low-pass passes DC
    # the last shear of each scale (k = 0) responds to vertical lines (slope 0)
    ends = [2, 2 + 5]  # scale 1: 3 shears, scale 2: 5 shears
    for e in ends:
        assert _on_line(dec[e] ** 2, 0.0, n).max() > 0.3


def test_spectra_are_the_real_fft_of_centred_padding():
    frame = build_frame(2)
    spectra = frame_spectra(2, (40, 48))
    assert spectra.dec.shape == (frame.channels, 40, 25)
    canvas = np.zeros((40, 48))
    k = frame.size
    canvas[20 - k // 2 : 20 - k // 2 + k, 24 - k // 2 : 24 - k // 2 + k] = frame.dec[3]
    direct = np.fft.rfft2(np.fft.ifftshift(canvas))
    np.testing.assert_allclose(spectra.dec[3], direct.real, atol=1e-12)
    assert np.abs(direct.imag).max() < 1e-6
    np.testing.assert_allclose(spectra.thresholds_scale, frame.weights * k / np.sqrt(40 * 48))


def test_bad_scale_count_is_refused():
    with pytest.raises(ValueError, match="scales"):
        build_frame(7)
    with pytest.raises(ValueError, match="smaller than the frame"):
        frame_spectra(3, (32, 128))


def test_stabilised_dual_caps_the_partition_at_one_and_keeps_the_authors_elsewhere():
    auth = frame_spectra(1, (20, 54), stabilised=False)
    stab = frame_spectra(1, (20, 54))
    p_auth = (auth.dec * auth.rec).sum(0)
    p_stab = (stab.dec * stab.rec).sum(0)
    assert p_auth.max() > 1.1  # zero-padding makes the authors' partition overshoot
    assert p_stab.max() <= 1.0 + 1e-12
    fine = p_auth <= 1.0
    np.testing.assert_array_equal(stab.rec[:, fine], auth.rec[:, fine])


@pytest.mark.parametrize("width", [162, 161])
def test_tight_frame_spectra_are_real_and_even(width):
    """The engine transforms EPIs in pairs (real and imaginary part of one complex FFT), which
    is exact only for filters with H(-w) = H(w); the Nyquist column of an even width stands for
    +1/2 and -1/2 at once and must be symmetric in omega_t too.  Tightness is kept."""
    from lfcl.engine import full_spectrum
    from lfcl.tightframe import directions_per_scale, tight_frame_spectra

    h = 80
    spectra = tight_frame_spectra(3, (h, width), 0.4, tuple(directions_per_scale(3, 3.2, 2.0)))
    full = full_spectrum(spectra.dec, width)
    mirrored = full[:, (-np.arange(h)) % h][:, :, (-np.arange(width)) % width]
    assert np.abs(mirrored - full).max() < 1e-12
    assert (spectra.dec**2).sum(axis=0).max() < 1 + 1e-9

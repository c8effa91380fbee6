"""The Fourier head's analytic ∂S/∂t, ∂S/∂x against autograd and central differences (float64)."""

import math

import pytest
import torch

from drillpinn.models import FourierHead

H = 1e-6  # central-difference step: truncation ~ H² |S'''| ≈ 1e-9, round-off ~ 1e-16 / H


@pytest.fixture(params=[1, 3], ids=["1-layer-branch", "3-layer-branch"])
def head_and_coefficients(request):
    head = FourierHead(
        d_model=8,
        n_modes=5,
        coord_hidden=6,
        coord_layers=request.param,
        max_freq_t=6.0,
        max_freq_x=2.0,
    ).double()
    latent = torch.randn(3, 8, dtype=torch.float64)
    # Make the coordinate branch matter: at initialisation its output layer is tiny.
    with torch.no_grad():
        head.coords.out.weight.normal_(std=1.0)
        head.coords.out.bias.normal_(std=1.0)
    return head, head.coefficients(latent)


def test_derivatives_match_autograd(head_and_coefficients):
    head, coef = head_and_coefficients
    coords = torch.rand(3, 11, 2, dtype=torch.float64, requires_grad=True)
    values, d_dt, d_dx = head.evaluate_with_derivatives(coef, coords)
    for c in range(2):
        # Points are independent, so the gradient of the sum is the pointwise derivative.
        (grad,) = torch.autograd.grad(values[..., c].sum(), coords, retain_graph=True)
        torch.testing.assert_close(d_dt[..., c], grad[..., 0], rtol=1e-12, atol=1e-12)
        torch.testing.assert_close(d_dx[..., c], grad[..., 1], rtol=1e-12, atol=1e-12)


def test_derivatives_match_central_differences(head_and_coefficients):
    head, coef = head_and_coefficients
    coords = torch.rand(3, 11, 2, dtype=torch.float64)
    with torch.no_grad():
        _, d_dt, d_dx = head.evaluate_with_derivatives(coef, coords)
        for d, analytic in ((0, d_dt), (1, d_dx)):
            step = torch.zeros(2, dtype=torch.float64)
            step[d] = H
            numeric = (head.evaluate(coef, coords + step) - head.evaluate(coef, coords - step)) / (
                2 * H
            )
            torch.testing.assert_close(analytic, numeric, rtol=1e-6, atol=1e-6)


def test_values_agree_between_both_paths(head_and_coefficients):
    head, coef = head_and_coefficients
    coords = torch.rand(3, 11, 2, dtype=torch.float64)
    values, _, _ = head.evaluate_with_derivatives(coef, coords)
    torch.testing.assert_close(head.evaluate(coef, coords), values, rtol=1e-14, atol=1e-14)


def test_matches_the_closed_form_without_envelope():
    # With the coordinate branch silenced (e = 1) S is the plain sum of cosines.
    head = FourierHead(
        d_model=4, n_modes=3, coord_hidden=4, coord_layers=1, max_freq_t=8.0, max_freq_x=2.0
    ).double()
    with torch.no_grad():
        head.coords.out.weight.zero_()
    coef = head.coefficients(torch.randn(2, 4, dtype=torch.float64))
    coords = torch.rand(2, 7, 2, dtype=torch.float64)
    t, x = coords[..., 0, None, None], coords[..., 1, None, None]  # (batch, points, 1, 1)
    theta = 2 * math.pi * (coef.freq_t[:, None, None] * t + coef.freq_x[:, None, None] * x)
    wave = coef.amplitude[:, None] * torch.cos(theta + coef.phase[:, None])  # (b, p, C, M)
    expected = coef.bias[:, None] + wave.sum(-1)
    torch.testing.assert_close(head.evaluate(coef, coords), expected, rtol=1e-12, atol=1e-12)


def test_frequencies_stay_bounded_for_extreme_latents():
    head = FourierHead(
        d_model=4, n_modes=8, coord_hidden=4, coord_layers=1, max_freq_t=64.0, max_freq_x=4.0
    )
    coef = head.coefficients(1e4 * torch.randn(16, 4))
    assert 0 <= coef.freq_t.min() and coef.freq_t.max() <= 64.0
    assert coef.freq_x.abs().max() <= 4.0


def test_initial_time_frequencies_cover_the_band():
    head = FourierHead(
        d_model=16, n_modes=32, coord_hidden=8, coord_layers=1, max_freq_t=64.0, max_freq_x=4.0
    )
    latent = torch.nn.functional.layer_norm(torch.randn(64, 16), (16,))  # like the CLS output
    k = head.coefficients(latent).freq_t  # (wells, modes)
    grid = (torch.arange(32) + 0.5) * 2.0  # the even grid (m + ½) · 64 / 32
    # Around the grid on average (14 cycles/window, a 7 s period, is covered), spread per well.
    assert (k.mean(0) - grid).abs().max() < 1.0
    assert 0.1 < k.std(0).mean() < 3.0


def _meshgrid_values(head, coef, t, x):
    coords = torch.stack(torch.meshgrid(t, x, indexing="ij"), dim=-1).reshape(1, -1, 2)
    return head.evaluate(coef, coords).reshape(coef.bias.shape[0], t.numel(), x.numel(), 2)


def test_grid_evaluation_equals_pointwise_evaluation(head_and_coefficients):
    # The separable path (shared first-layer rows, cos(α + β) expanded) is the same function.
    head, coef = head_and_coefficients
    t = torch.rand(13, dtype=torch.float64)
    x = torch.rand(4, dtype=torch.float64)
    with torch.no_grad():
        grid = head.evaluate_grid(coef, t, x)
        expected = _meshgrid_values(head, coef, t, x)
    assert grid.shape == (3, 13, 4, 2)
    torch.testing.assert_close(grid, expected, rtol=1e-12, atol=1e-12)


def test_grid_evaluation_passes_gradients_like_pointwise(head_and_coefficients):
    head, _ = head_and_coefficients
    latent = torch.randn(2, 8, dtype=torch.float64, requires_grad=True)
    t, x = torch.rand(5, dtype=torch.float64), torch.rand(3, dtype=torch.float64)
    (g_grid,) = torch.autograd.grad(
        head.evaluate_grid(head.coefficients(latent), t, x).square().sum(), latent
    )
    (g_point,) = torch.autograd.grad(
        _meshgrid_values(head, head.coefficients(latent), t, x).square().sum(), latent
    )
    torch.testing.assert_close(g_grid, g_point, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("max_points", [1, 7, 24, 10_000])
def test_state_field_on_grid_in_blocks_of_times(head_and_coefficients, max_points):
    from drillpinn.models.fourier import StateField

    head, coef = head_and_coefficients
    field = StateField(head, coef)
    t, x = torch.rand(9, dtype=torch.float64), torch.rand(4, dtype=torch.float64)
    with torch.no_grad():
        torch.testing.assert_close(
            field.on_grid(t, x, max_points=max_points), head.evaluate_grid(coef, t, x)
        )


@pytest.mark.parametrize(
    "t_shape, x_shape, max_points, match",
    [((3, 1), (4,), None, "1-D"), ((3,), (2, 2), None, "1-D"), ((3,), (4,), 0, "max_points")],
)
def test_state_field_on_grid_rejects_bad_arguments(
    head_and_coefficients, t_shape, x_shape, max_points, match
):
    from drillpinn.models.fourier import StateField

    head, coef = head_and_coefficients
    field = StateField(head, coef)
    with pytest.raises(ValueError, match=match):
        field.on_grid(torch.rand(t_shape), torch.rand(x_shape), max_points=max_points)


def test_grid_results_do_not_alias_the_scratch_buffers(head_and_coefficients):
    # Inference reuses per-thread buffers: an earlier result must survive a later call.
    head, coef = head_and_coefficients
    t, x = torch.rand(6, dtype=torch.float64), torch.rand(5, dtype=torch.float64)
    with torch.no_grad():
        first = head.evaluate_grid(coef, t, x)
        kept = first.clone()
        head.evaluate_grid(coef, torch.rand(9, dtype=torch.float64), x)  # larger: buffers grow
        head.evaluate_grid(coef, t[:2], x)  # smaller: views of the grown buffers
    torch.testing.assert_close(first, kept, rtol=0, atol=0)


def test_grid_evaluation_in_another_thread_gives_the_same_values(head_and_coefficients):
    from concurrent.futures import ThreadPoolExecutor

    head, coef = head_and_coefficients
    t, x = torch.rand(7, dtype=torch.float64), torch.rand(3, dtype=torch.float64)

    def run():
        with torch.no_grad():
            return head.evaluate_grid(coef, t, x)

    with ThreadPoolExecutor(2) as pool:
        results = [f.result() for f in [pool.submit(run) for _ in range(4)]]
    for r in results:
        torch.testing.assert_close(r, run(), rtol=0, atol=0)


def test_scratch_buffers_serve_both_inference_and_no_grad_mode(head_and_coefficients):
    head, coef = head_and_coefficients
    t, x = torch.rand(6, dtype=torch.float64), torch.rand(5, dtype=torch.float64)
    with torch.inference_mode():
        in_inference = head.evaluate_grid(coef, t, x)
    with torch.no_grad():
        in_no_grad = head.evaluate_grid(coef, t, x)
    with torch.inference_mode():
        again = head.evaluate_grid(coef, t, x)
    torch.testing.assert_close(in_inference, in_no_grad, rtol=0, atol=0)
    torch.testing.assert_close(again, in_no_grad, rtol=0, atol=0)

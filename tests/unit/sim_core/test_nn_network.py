"""The cascade-forward network (thesis eqs. 4.14-4.19), its Jacobian and LM training."""

import json

import numpy as np
import pytest

from sim_core.methods.nn.network import CascadeNet, Scaling, train_lm


@pytest.mark.parametrize(("n_in", "n_out"), [(4, 2), (2, 1)])
def test_jacobian_matches_central_differences(n_in, n_out):
    net = CascadeNet(n_in, n_out)
    rng = np.random.default_rng(3)
    chi = net.initial(rng) + rng.normal(0.0, 0.5, net.n_params)  # away from the small start
    p = rng.uniform(-1.2, 1.2, (7, n_in))
    y, jac = net.jacobian(chi, p)
    np.testing.assert_array_equal(y, net.forward(chi, p))
    fd = np.empty_like(jac)
    h = 1e-6
    for i in range(net.n_params):
        d = np.zeros(net.n_params)
        d[i] = h
        fd[:, i] = ((net.forward(chi + d, p) - net.forward(chi - d, p)) / (2 * h)).ravel()
    assert jac.shape == (7 * n_out, net.n_params)
    np.testing.assert_allclose(jac, fd, atol=1e-7, rtol=1e-6)


def test_cascade_connections_reach_the_output():
    """The output depends on the inputs directly (IW3), not only through the hidden layers."""
    net = CascadeNet(3, 1)
    chi = np.zeros(net.n_params)
    w = net.unpack(chi)
    w["IW3"][0, 1] = 2.0  # a view: writes into chi
    p = np.array([[0.1, 0.3, -0.2]])
    assert net.forward(chi, p)[0, 0] == pytest.approx(0.6)


def test_lm_fits_a_smooth_map_and_keeps_the_best_validation_weights():
    rng = np.random.default_rng(0)
    p = rng.uniform(-1, 1, (400, 2))
    t = np.column_stack([np.sin(2 * p[:, 0]) * p[:, 1]])
    net = CascadeNet(2, 1, (8, 8))
    chi0 = net.initial(rng)
    chi, log = train_lm(net, chi0, p[:300], t[:300], p[300:], t[300:], epochs=40)
    assert log.train_mse[-1] < 1e-3 * log.train_mse[0]
    best = int(np.argmin(log.validation_mse))
    e = t[300:] - net.forward(chi, p[300:])
    assert float(np.mean(e * e)) == pytest.approx(log.validation_mse[best])
    assert log.epochs <= 40 and log.stop_reason


def test_scaling_maps_the_training_range_to_unit_box():
    data = np.array([[0.0, 5.0, 2.0], [10.0, 7.0, 2.0]])
    s = Scaling.fit(data)
    np.testing.assert_allclose(s.to_unit(data), [[-1.0, -1.0, 0.0], [1.0, 1.0, 0.0]])
    np.testing.assert_allclose(s.from_unit(s.to_unit(data)), data)


def test_float_repr_round_trip_is_exact():
    """The model file relies on JSON floats round-tripping exactly (bit-identical reload)."""
    x = np.random.default_rng(1).normal(size=1000)
    back = np.array(json.loads(json.dumps(x.tolist())))
    assert np.array_equal(back, x)

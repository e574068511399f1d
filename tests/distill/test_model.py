from __future__ import annotations

import torch

from clare.distill.model import ModelConfig, TrackerNet


def reference_cell(net: TrackerNet, recurrent: torch.nn.Linear) -> torch.nn.GRUCell:
    """nn.GRUCell on [x || y] with the net's input weights and the given recurrent weights."""
    d = net.dim
    ref = torch.nn.GRUCell(net.w_e.in_features + d, d)
    with torch.no_grad():
        ref.weight_ih.copy_(torch.cat([net.w_e.weight, net.w_y.weight], dim=1))
        ref.bias_ih.copy_(net.w_y.bias)
        ref.weight_hh.copy_(recurrent.weight)
        ref.bias_hh.copy_(recurrent.bias)
    return ref


def test_cell_with_context_equals_grucell_on_event_and_task():
    """h' = F(e, h | y) with W_y y + b computed once is nn.GRUCell on [x || y]."""
    torch.manual_seed(0)
    d, n = 8, 3
    net = TrackerNet(ModelConfig(n_events=n, dim=d, n_tasks=2, n_states=3, decoder_hidden=5))
    ref = reference_cell(net, net.w_h)
    y = torch.randn(4, d)
    h = torch.randn(4, d)
    ev = (torch.rand(4, n) < 0.5).float()
    ctx = net.context(y)
    x = torch.cat([ev, torch.zeros(4, 1), y], dim=1)
    torch.testing.assert_close(net.step(h, ev, ctx), ref(x, h))
    x0 = torch.cat([torch.zeros(4, n), torch.ones(4, 1), y], dim=1)
    torch.testing.assert_close(net.start(h, ctx), ref(x0, h))


def test_unroll_matches_stepping_and_grounding_replaces_h():
    torch.manual_seed(1)
    d, n, T = 6, 2, 5
    net = TrackerNet(ModelConfig(n, d, 2, 3, 4))
    y, h0 = torch.randn(3, d), torch.zeros(3, d)
    ev = torch.rand(3, T, n) < 0.5
    hidden, logits = net.unroll(y, h0, ev)
    ctx = net.context(y)
    h = net.start(h0, ctx)
    for t in range(T):
        h = net.step(h, ev[:, t], ctx)
    torch.testing.assert_close(hidden[:, -1], h)
    assert logits.shape == (3, T + 1, 5)
    # grounding at step 2 of row 0: the rest of row 0 follows from g, rows 1-2 are unchanged
    g = torch.randn(3, T, d)
    ground = torch.zeros(3, T, dtype=torch.bool)
    ground[0, 2] = True
    hg, _ = net.unroll(y, h0, ev, ground, g)
    torch.testing.assert_close(hg[1:], hidden[1:])
    torch.testing.assert_close(hg[0, 3], net.step(g[0:1, 2], ev[0:1, 2], ctx[0:1])[0])


def test_start_cell_is_a_grucell_of_its_own_and_event_steps_never_read_it():
    """With ``start_cell`` the start step is nn.GRUCell with W_s in place of W_h; event steps
    still use W_h, so changing W_s moves the start step only."""
    torch.manual_seed(2)
    d, n = 8, 3
    net = TrackerNet(ModelConfig(n_events=n, dim=d, n_tasks=2, n_states=3, decoder_hidden=5,
                                 start_cell=True))
    ref = reference_cell(net, net.w_s)
    y, h = torch.randn(4, d), torch.randn(4, d)
    ctx = net.context(y)
    x0 = torch.cat([torch.zeros(4, n), torch.ones(4, 1), y], dim=1)
    torch.testing.assert_close(net.start(h, ctx), ref(x0, h))
    ev = (torch.rand(4, n) < 0.5).float()
    before = net.step(h, ev, ctx)
    with torch.no_grad():
        net.w_s.weight.add_(1.0)
    torch.testing.assert_close(net.step(h, ev, ctx), before)
    assert not torch.allclose(net.start(h, ctx), ref(x0, h))


def test_start_cell_option_leaves_the_other_initial_weights_unchanged():
    """W_s is drawn last, so with one seed the two variants start from the same W_e, W_y, W_h
    and decoder: a comparison of the option measures the start cell, not another draw."""
    torch.manual_seed(3)
    plain = TrackerNet(ModelConfig(3, 8, 2, 3, 5))
    torch.manual_seed(3)
    own = TrackerNet(ModelConfig(3, 8, 2, 3, 5, start_cell=True))
    assert plain.w_s is None
    for name, p in plain.named_parameters():
        torch.testing.assert_close(own.get_parameter(name), p)

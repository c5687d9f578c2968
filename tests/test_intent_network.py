"""The intent CNN: the paper's layer stack, the inferred flatten size, causality, config errors."""

import pytest
import torch
from torch import nn

from intent.network import IntentNet, IntentNetConfig, PairMaxPool1d


def test_the_paper_layer_stack_four_conv_pool_blocks_one_batch_norm_two_dense():
    net = IntentNet(IntentNetConfig(num_classes=6, head="flatten", length_frames=1000))
    kinds = [type(layer).__name__ for layer in net.modules() if not isinstance(layer, (nn.Sequential, IntentNet))]
    pools = [layer for layer in net.modules() if isinstance(layer, nn.MaxPool1d)]
    assert kinds.count("CausalConv1d") == 4 and len(pools) == 4
    assert kinds.count("BatchNorm1d") == 1 and kinds.count("Linear") == 2
    assert all(pool.kernel_size == 2 and pool.stride == 2 for pool in net.modules() if isinstance(pool, nn.MaxPool1d))


@pytest.mark.parametrize("length", [1000, 2000, 1234])
def test_the_flatten_size_follows_from_the_input_length(length):
    config = IntentNetConfig(num_classes=3, head="flatten", length_frames=length)
    net = IntentNet(config).eval()
    first_dense = net.dense[1]
    # Four poolings by 2 (floor each time), times the last width.
    expected = length
    for _ in range(4):
        expected //= 2
    assert first_dense.in_features == expected * config.widths[-1]
    assert net(torch.zeros(2, 24, length)).shape == (2, 3)
    with pytest.raises(ValueError, match="takes L = "):
        net(torch.zeros(2, 24, length + 16))


def test_the_average_head_takes_any_length_and_is_causal():
    torch.manual_seed(0)
    net = IntentNet(IntentNetConfig(num_classes=4)).eval()
    frames = torch.randn(1, 24, 640)
    seen = 320
    before = net(frames, torch.tensor([seen]))
    perturbed = frames.clone()
    perturbed[:, :, seen:] = torch.randn(1, 24, 640 - seen) * 50.0
    after = net(perturbed, torch.tensor([seen]))
    torch.testing.assert_close(before, after)
    # And equal to running the prefix alone, without the future frames at all.
    torch.testing.assert_close(before, net(frames[:, :, :seen]))
    assert not torch.allclose(net(frames), before)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"num_classes": 1}, "num_classes"),
        ({"num_classes": 3, "widths": (8, 8, 8)}, "exactly 4"),
        ({"num_classes": 3, "head": "max"}, "head must be"),
        ({"num_classes": 3, "dropout": 1.0}, "dropout"),
        ({"num_classes": 3, "head": "flatten", "length_frames": 8}, "length_frames"),
    ],
)
def test_bad_configs_name_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        IntentNetConfig(**kwargs)


def test_wrong_input_shapes_are_refused():
    net = IntentNet(IntentNetConfig(num_classes=3)).eval()
    with pytest.raises(ValueError, match=r"\(B, 24, L\)"):
        net(torch.zeros(1, 23, 100))
    with pytest.raises(ValueError, match="at least 1 frame"):
        net(torch.zeros(1, 24, 0))
    with pytest.raises(ValueError, match=r"every trial needs 1 to 64 valid frames \(L\), got \[64, 0\]"):
        net(torch.zeros(2, 24, 64), torch.tensor([64, 0]))
    with pytest.raises(ValueError, match="1 to 64 valid frames"):
        net(torch.zeros(2, 24, 64), torch.tensor([64, 65]))


def test_a_trial_shorter_than_one_feature_is_padded_causally_with_zeros():
    torch.manual_seed(0)
    net = IntentNet(IntentNetConfig(num_classes=4)).eval()
    short = torch.randn(1, 24, 5)
    alone = net(short, torch.tensor([5]))
    assert alone.shape == (1, 4) and torch.isfinite(alone).all()
    # The same as padding it on the left by hand with the standardised mean (zeros) to 16 frames.
    torch.testing.assert_close(alone, net(torch.cat([torch.zeros(1, 24, 11), short], dim=2)))
    torch.testing.assert_close(alone, net(short))
    # Its frames matter: another short trial gets other logits.
    assert not torch.allclose(alone, net(torch.randn(1, 24, 5), torch.tensor([5])))


def test_padding_a_short_trial_is_masked_and_leaves_longer_trials_alone():
    torch.manual_seed(1)
    net = IntentNet(IntentNetConfig(num_classes=4)).eval()
    long, short = torch.randn(1, 24, 200), torch.randn(1, 24, 7)
    long_alone, short_alone = net(long, torch.tensor([200])), net(short, torch.tensor([7]))
    for scale in (0.0, 50.0, -1e3):
        batch = torch.randn(2, 24, 200) * scale
        batch[0] = long[0]
        batch[1, :, :7] = short[0]
        both = net(batch, torch.tensor([200, 7]))
        torch.testing.assert_close(both[0:1], long_alone)
        torch.testing.assert_close(both[1:2], short_alone)
    # A longer trial with frames after its valid ones: still its own prediction.
    batch = torch.randn(2, 24, 200) * 10.0
    batch[0, :, :120] = long[0, :, :120]
    batch[1, :, :7] = short[0]
    torch.testing.assert_close(net(batch, torch.tensor([120, 7]))[0:1], net(long[:, :, :120]))


@pytest.mark.parametrize("length", [2, 15, 16, 101])
def test_the_pair_pooling_is_max_pool_2_stride_2(length):
    frames = torch.randn(3, 5, length)
    torch.testing.assert_close(PairMaxPool1d()(frames), nn.functional.max_pool1d(frames, 2, 2))

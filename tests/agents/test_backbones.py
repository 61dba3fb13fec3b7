"""ResNet backbones: torchvision key/shape compatibility, parameter counts, widths, outputs."""

from __future__ import annotations

import pytest
import torch

from pcsg_bench.agents.backbones import (
    ResNet,
    count_parameters,
    load_torchvision_weights,
    resnet18,
    resnet34,
    stage_widths,
)


def torchvision_resnet_shapes(
    blocks: tuple[int, int, int, int], in_channels: int = 3, num_classes: int | None = 1000
) -> dict[str, tuple[int, ...]]:
    """Expected state_dict keys and shapes of torchvision's resnet18/34, written out from the
    architecture (He et al. 2016 Table 1 + torchvision's naming), independent of backbones.py."""
    shapes: dict[str, tuple[int, ...]] = {}

    def bn(prefix: str, c: int) -> None:
        for name in ("weight", "bias", "running_mean", "running_var"):
            shapes[f"{prefix}.{name}"] = (c,)
        shapes[f"{prefix}.num_batches_tracked"] = ()

    shapes["conv1.weight"] = (64, in_channels, 7, 7)
    bn("bn1", 64)
    inplanes = 64
    for stage, (planes, n) in enumerate(zip((64, 128, 256, 512), blocks, strict=True), start=1):
        for b in range(n):
            p = f"layer{stage}.{b}"
            shapes[f"{p}.conv1.weight"] = (planes, inplanes if b == 0 else planes, 3, 3)
            bn(f"{p}.bn1", planes)
            shapes[f"{p}.conv2.weight"] = (planes, planes, 3, 3)
            bn(f"{p}.bn2", planes)
            if b == 0 and stage > 1:  # stride-2 first block of stages 2..4 projects
                shapes[f"{p}.downsample.0.weight"] = (planes, inplanes, 1, 1)
                bn(f"{p}.downsample.1", planes)
        inplanes = planes
    if num_classes is not None:
        shapes["fc.weight"] = (num_classes, 512)
        shapes["fc.bias"] = (num_classes,)
    return shapes


@pytest.mark.parametrize(
    ("factory", "blocks", "n_keys"), [(resnet18, (2, 2, 2, 2), 122), (resnet34, (3, 4, 6, 3), 218)]
)
def test_torchvision_state_dict_loads(factory, blocks, n_keys) -> None:
    expected = torchvision_resnet_shapes(blocks)
    assert len(expected) == n_keys  # torchvision's resnet18/34 state_dict lengths
    model = factory(num_classes=1000)
    got = {k: tuple(v.shape) for k, v in model.state_dict().items()}
    assert got == expected
    g = torch.Generator().manual_seed(0)
    fake = {k: (torch.randn(s, generator=g) if s else torch.tensor(7)) for k, s in expected.items()}
    model.load_state_dict(fake, strict=True)
    assert torch.equal(model.layer4[1].conv2.weight, fake["layer4.1.conv2.weight"])


def test_parameter_counts_match_reference() -> None:
    assert count_parameters(resnet34()) == 21_284_672  # 21.28 M without head
    assert count_parameters(resnet18(in_channels=2)) == 11_173_376  # 11.17 M, 2-channel input
    assert count_parameters(resnet34(num_classes=1000)) == 21_797_672  # torchvision resnet34
    assert count_parameters(resnet18(num_classes=1000)) == 11_689_512  # torchvision resnet18


def test_load_torchvision_weights_adapts_input_planes_and_drops_head() -> None:
    src = resnet18(num_classes=1000)
    sd = src.state_dict()
    dst = resnet18(in_channels=2)
    load_torchvision_weights(dst, sd)
    expected = sd["conv1.weight"].mean(1, keepdim=True).repeat(1, 2, 1, 1) * 1.5
    assert torch.allclose(dst.conv1.weight, expected)
    assert torch.equal(dst.layer3[0].downsample[0].weight, sd["layer3.0.downsample.0.weight"])
    assert dst.fc is None


def test_load_torchvision_weights_rejects_mismatch() -> None:
    sd = resnet18(num_classes=1000).state_dict()
    with pytest.raises(ValueError, match=r"missing keys \['layer1.2"):
        load_torchvision_weights(resnet34(), sd)
    with pytest.raises(ValueError, match="shape mismatches"):
        load_torchvision_weights(resnet18(width=0.5), sd)


@pytest.mark.parametrize("width", [0.25, 0.5, 1.0])
def test_width_multiplier_and_outputs(width: float) -> None:
    widths = stage_widths(width)
    assert widths == tuple(round(c * width) for c in (64, 128, 256, 512))
    net = ResNet(18, in_channels=5, width=width).eval()
    assert net.layer2[0].conv1.out_channels == widths[1]
    x = torch.randn(2, 5, 96, 128)
    with torch.no_grad():
        fmap = net.feature_map(x)
        feats = net.features(x)
        out = net(x)
    assert fmap.shape == (2, widths[3], 3, 4)  # stride 32
    assert feats.shape == (2, widths[3])
    assert torch.allclose(feats, fmap.mean(dim=(2, 3)), atol=1e-6)
    assert torch.equal(out, feats)  # no head: forward = pooled features


def test_head_and_validation() -> None:
    net = resnet34(num_classes=10).eval()
    with torch.no_grad():
        assert net(torch.randn(1, 3, 64, 64)).shape == (1, 10)
    with pytest.raises(ValueError, match="depth"):
        ResNet(50)
    with pytest.raises(ValueError, match="width"):
        ResNet(18, width=0.0)
    with pytest.raises(ValueError, match=r"\(B, 3, H, W\)"):
        net(torch.randn(1, 2, 64, 64))

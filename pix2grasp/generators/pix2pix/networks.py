"""Pix2Pix networks, the same as the reference pytorch-CycleGAN-and-pix2pix ``networks.py``.

* :class:`UnetGenerator` - the U-Net built recursively from
  :class:`UnetSkipConnectionBlock`; ``unet_256`` has 8 downsamplings (7 for
  128 px), BatchNorm, and dropout 0.5 in the three innermost decoder blocks
  (the "ngf * 8" blocks between the innermost and the outer ones).
* :class:`NLayerDiscriminator` - the conditional PatchGAN on ``cat(A, B)``:
  3 layers give a 70x70 receptive field, 1 layer 16x16.
* :class:`PixelDiscriminator` - the 1x1 PatchGAN.

Weights start from N(0, 0.02) (BatchNorm weights N(1, 0.02)), as
``init_weights(net, 'normal', 0.02)``. Parameter counts equal the
reference's: unet_256 with ngf 64 has 54,413,955; D70 2,768,705, D16
139,585 and D1 9,024 with ndf 64 on 6 input channels.

Beyond the reference, :class:`RectangleLayerGenerator` wraps a U-Net so
that it predicts only the rectangle layer (an opacity and a colour mix of
the two edge colours) composited over A, which removes input copying. With
``outline`` set (the ``region`` head) its opacity is not painted directly:
the U-Net paints the rectangle's region and the layer is that region's
outline, so that whatever the network is unsure of, it draws a closed,
thin outline and never a solid patch.
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from torch import nn

from .config import HEADS
from .tensors import to_tensor

__all__ = [
    "UnetSkipConnectionBlock",
    "UnetGenerator",
    "RectangleLayerGenerator",
    "outline_of",
    "HEADS",
    "NLayerDiscriminator",
    "PixelDiscriminator",
    "define_G",
    "define_D",
    "init_weights",
    "count_parameters",
    "downsamplings_for",
]


class UnetSkipConnectionBlock(nn.Module):
    """One level of the U-Net: down, the submodule, up, and the skip connection.

    ``X -------------------identity---------------------
      |-- downsampling -- |submodule| -- upsampling --|``
    """

    def __init__(self, outer_nc, inner_nc, input_nc=None, submodule=None, outermost=False, innermost=False,
                 norm_layer=nn.BatchNorm2d, use_dropout=False):
        super().__init__()
        self.outermost = outermost
        use_bias = norm_layer.func == nn.InstanceNorm2d if isinstance(norm_layer, functools.partial) \
            else norm_layer == nn.InstanceNorm2d
        if input_nc is None:
            input_nc = outer_nc
        downconv = nn.Conv2d(input_nc, inner_nc, kernel_size=4, stride=2, padding=1, bias=use_bias)
        downrelu = nn.LeakyReLU(0.2, True)
        downnorm = norm_layer(inner_nc)
        uprelu = nn.ReLU(True)
        upnorm = norm_layer(outer_nc)
        if outermost:
            upconv = nn.ConvTranspose2d(inner_nc * 2, outer_nc, kernel_size=4, stride=2, padding=1)
            model = [downconv, submodule, uprelu, upconv, nn.Tanh()]
        elif innermost:
            upconv = nn.ConvTranspose2d(inner_nc, outer_nc, kernel_size=4, stride=2, padding=1, bias=use_bias)
            model = [downrelu, downconv, uprelu, upconv, upnorm]
        else:
            upconv = nn.ConvTranspose2d(inner_nc * 2, outer_nc, kernel_size=4, stride=2, padding=1, bias=use_bias)
            model = [downrelu, downconv, downnorm, submodule, uprelu, upconv, upnorm]
            if use_dropout:
                model += [nn.Dropout(0.5)]
        self.model = nn.Sequential(*model)

    def forward(self, x):
        if self.outermost:
            return self.model(x)
        return torch.cat([x, self.model(x)], 1)


class UnetGenerator(nn.Module):
    """The reference U-Net generator.

    Parameters
    ----------
    input_nc, output_nc : int
        Channels in and out (3 and 3 for RGB; 4 in with the object mask).
    num_downs : int
        Downsamplings: 8 for 256 px (``unet_256``), 7 for 128 px.
    ngf : int
        Filters in the last conv layer.
    use_dropout : bool
        Dropout 0.5 in the ``num_downs - 5`` innermost decoder blocks (three for unet_256).
    """

    def __init__(self, input_nc=3, output_nc=3, num_downs=8, ngf=64, norm_layer=nn.BatchNorm2d, use_dropout=True):
        super().__init__()
        block = UnetSkipConnectionBlock(ngf * 8, ngf * 8, input_nc=None, submodule=None, norm_layer=norm_layer,
                                        innermost=True)
        for _ in range(num_downs - 5):
            block = UnetSkipConnectionBlock(ngf * 8, ngf * 8, input_nc=None, submodule=block, norm_layer=norm_layer,
                                            use_dropout=use_dropout)
        block = UnetSkipConnectionBlock(ngf * 4, ngf * 8, input_nc=None, submodule=block, norm_layer=norm_layer)
        block = UnetSkipConnectionBlock(ngf * 2, ngf * 4, input_nc=None, submodule=block, norm_layer=norm_layer)
        block = UnetSkipConnectionBlock(ngf, ngf * 2, input_nc=None, submodule=block, norm_layer=norm_layer)
        self.model = UnetSkipConnectionBlock(output_nc, ngf, input_nc=input_nc, submodule=block, outermost=True,
                                             norm_layer=norm_layer)

    def forward(self, x):
        return self.model(x)


class RectangleLayerGenerator(nn.Module):
    """A U-Net that paints only the rectangle layer over its input image.

    The U-Net's three outputs are an opacity ``alpha`` and a mix ``m`` between
    the plate and opening colours (plus one spare channel); the output is
    ``A * (1 - alpha) + colour(m) * alpha`` in [-1, 1]. The network cannot copy
    or damage the input, and its only job is where the lines go.

    With ``outline = t`` the first channel is instead the rectangle's region
    ``r`` in [0, 1] and ``alpha`` is :func:`outline_of` ``(r, t)``, so lines
    are ``t`` pixels wide like the drawn targets.

    Parameters
    ----------
    unet : UnetGenerator
        With ``output_nc = 3``.
    plate_color, opening_color : tuple of int
        RGB in 0..255.
    outline : int, optional
        Line width in pixels of the region's outline; None paints ``alpha`` directly.

    Examples
    --------
    >>> g = RectangleLayerGenerator(UnetGenerator(3, 3, 5, 8), outline=2)
    >>> image, layers = g(torch.zeros(1, 3, 32, 32), with_layers=True)  # layers: region, colour mix
    >>> image.shape, layers.shape
    (torch.Size([1, 3, 32, 32]), torch.Size([1, 2, 32, 32]))
    """

    def __init__(self, unet: UnetGenerator, plate_color=(0, 255, 0), opening_color=(255, 255, 0),
                 outline: int | None = None):
        super().__init__()
        self.unet = unet
        self.outline = outline
        self.register_buffer("plate", to_tensor(np.reshape(plate_color, (1, 1, 1, 3)).astype(np.float32)))
        self.register_buffer("opening", to_tensor(np.reshape(opening_color, (1, 1, 1, 3)).astype(np.float32)))

    def forward(self, x, with_layers: bool = False):
        out = self.unet(x)  # tanh output in [-1, 1]
        layers = (out[:, :2] + 1) / 2  # alpha (or the region) and the colour mix, in [0, 1]
        first, mix = layers[:, :1], layers[:, 1:2]
        alpha = first if self.outline is None else outline_of(first, self.outline)
        colour = self.plate * (1 - mix) + self.opening * mix
        rgb = x[:, :3]
        image = rgb * (1 - alpha) + colour * alpha
        return (image, layers) if with_layers else image


def outline_of(region: torch.Tensor, width: int) -> torch.Tensor:
    """The morphological gradient of a soft region: dilation minus erosion, ``width`` pixels wide.

    Parameters
    ----------
    region : Tensor, shape (N, 1, H, W), values in [0, 1]
    width : int
        Line width in pixels, split between the outside (``width // 2``) and the inside.

    Returns
    -------
    outline : Tensor, shape (N, 1, H, W), values in [0, 1]
        1 on the band where the region's boundary is, 0 where it is flat.

    Examples
    --------
    >>> r = torch.zeros(1, 1, 8, 8); r[..., 2:6, 2:6] = 1
    >>> outline_of(r, 2)[0, 0, 1:7, 4].tolist()
    [1.0, 1.0, 0.0, 0.0, 1.0, 1.0]
    """
    out, inside = width // 2, width - width // 2
    dilated = nn.functional.max_pool2d(region, 2 * out + 1, 1, out) if out else region
    eroded = -nn.functional.max_pool2d(-region, 2 * inside + 1, 1, inside)
    return dilated - eroded


class NLayerDiscriminator(nn.Module):
    """The reference PatchGAN: ``n_layers = 3`` is the 70x70 discriminator, 1 the 16x16 one."""

    def __init__(self, input_nc, ndf=64, n_layers=3, norm_layer=nn.BatchNorm2d):
        super().__init__()
        use_bias = norm_layer.func == nn.InstanceNorm2d if isinstance(norm_layer, functools.partial) \
            else norm_layer == nn.InstanceNorm2d
        kw, padw = 4, 1
        sequence = [nn.Conv2d(input_nc, ndf, kernel_size=kw, stride=2, padding=padw), nn.LeakyReLU(0.2, True)]
        nf_mult = 1
        for n in range(1, n_layers):
            nf_mult_prev, nf_mult = nf_mult, min(2**n, 8)
            sequence += [nn.Conv2d(ndf * nf_mult_prev, ndf * nf_mult, kernel_size=kw, stride=2, padding=padw,
                                   bias=use_bias), norm_layer(ndf * nf_mult), nn.LeakyReLU(0.2, True)]
        nf_mult_prev, nf_mult = nf_mult, min(2**n_layers, 8)
        sequence += [nn.Conv2d(ndf * nf_mult_prev, ndf * nf_mult, kernel_size=kw, stride=1, padding=padw,
                               bias=use_bias), norm_layer(ndf * nf_mult), nn.LeakyReLU(0.2, True)]
        sequence += [nn.Conv2d(ndf * nf_mult, 1, kernel_size=kw, stride=1, padding=padw)]
        self.model = nn.Sequential(*sequence)

    def forward(self, x):
        return self.model(x)


class PixelDiscriminator(nn.Module):
    """The reference 1x1 PatchGAN (pixelGAN)."""

    def __init__(self, input_nc, ndf=64, norm_layer=nn.BatchNorm2d):
        super().__init__()
        use_bias = norm_layer.func == nn.InstanceNorm2d if isinstance(norm_layer, functools.partial) \
            else norm_layer == nn.InstanceNorm2d
        self.net = nn.Sequential(
            nn.Conv2d(input_nc, ndf, kernel_size=1, stride=1, padding=0), nn.LeakyReLU(0.2, True),
            nn.Conv2d(ndf, ndf * 2, kernel_size=1, stride=1, padding=0, bias=use_bias), norm_layer(ndf * 2),
            nn.LeakyReLU(0.2, True), nn.Conv2d(ndf * 2, 1, kernel_size=1, stride=1, padding=0, bias=use_bias))

    def forward(self, x):
        return self.net(x)


def init_weights(net: nn.Module, gain: float = 0.02) -> nn.Module:
    """The reference ``init_weights(net, 'normal', gain)``: conv weights N(0, gain), biases 0, BN N(1, gain)."""

    def init_func(m):
        name = m.__class__.__name__
        if hasattr(m, "weight") and ("Conv" in name or "Linear" in name):
            nn.init.normal_(m.weight.data, 0.0, gain)
            if getattr(m, "bias", None) is not None:
                nn.init.constant_(m.bias.data, 0.0)
        elif "BatchNorm2d" in name:
            nn.init.normal_(m.weight.data, 1.0, gain)
            nn.init.constant_(m.bias.data, 0.0)

    return net.apply(init_func)


def downsamplings_for(size: int) -> int:
    """U-Net depth for an image size: 8 for 256 px, 7 for 128 px (down to a 1x1 bottleneck).

    Raises
    ------
    ValueError
        ``size`` is not a power of two of at least 32.
    """
    n = int(size).bit_length() - 1
    if size < 32 or 2**n != size:
        raise ValueError(f"image size must be a power of two >= 32, got {size}")
    return n


def define_G(size: int = 256, ngf: int = 64, input_nc: int = 3, head: str = "image", use_dropout: bool = True,
             plate_color=(0, 255, 0), opening_color=(255, 255, 0), thickness: int = 2) -> nn.Module:
    """The generator: ``head='image'`` is the paper's (and the reference's) U-Net; ``'layer'`` paints the
    rectangle layer; ``'region'`` paints the rectangle's region and draws its outline ``thickness`` px wide."""
    if head not in HEADS:
        raise ValueError(f"generator head must be one of {', '.join(HEADS)}, got {head!r}")
    unet = UnetGenerator(input_nc, 3, downsamplings_for(size), ngf, use_dropout=use_dropout)
    if head == "image":
        return init_weights(unet)
    return init_weights(RectangleLayerGenerator(unet, plate_color, opening_color,
                                                thickness if head == "region" else None))


def define_D(patch: int = 70, ndf: int = 64, input_nc: int = 6) -> nn.Module:
    """The conditional discriminator on ``cat(A, B)``: patch 70 (3 layers), 16 (1 layer) or 1 (pixel)."""
    if patch == 70:
        net = NLayerDiscriminator(input_nc, ndf, n_layers=3)
    elif patch == 16:
        net = NLayerDiscriminator(input_nc, ndf, n_layers=1)
    elif patch == 1:
        net = PixelDiscriminator(input_nc, ndf)
    else:
        raise ValueError(f"patch must be 70, 16 or 1, got {patch}")
    return init_weights(net)


def count_parameters(net: nn.Module) -> int:
    """Trainable parameters."""
    return sum(p.numel() for p in net.parameters() if p.requires_grad)

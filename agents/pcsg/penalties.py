r"""P-CSG traffic-rule penalties on predicted waypoints (paper §III-E), pure torch and batched.

All functions take predicted waypoints ``w`` of shape (B, T, 2) in the ego frame (x forward, y left,
metres; ``w[:, 0]`` is the first predicted waypoint, 0.5 s ahead) and are differentiable in them.
With ``reduction="mean"`` they return the batch mean, i.e. the paper's expectation
:math:`\mathbb{E}_{\mathcal{X}\sim\mathcal{D}}[\cdot]` estimated on the batch (frames without the
indicator contribute 0; the release instead averages its red-light penalty over the red frames
only, i.e. it is larger by 1 / fraction-of-red-frames); ``"none"`` returns the per-frame values.

Desired speed (paper eq. "desired speed"): :math:`v = \lVert w_0 - w_1 \rVert / \Delta t`, where the
paper names :math:`w_0, w_1` "the first and second predicted waypoint" — i.e. indices 0 and 1 of the
prediction, not the start symbol (0, 0). :math:`\Delta t` = 0.5 s (dataset frame spacing). This is
the same quantity the PID controller uses as its target speed (``2 · ‖w1 − w0‖``).

Red light (paper): :math:`P_{tl} = \mathbb{E}[\mathbb{1}_{red} \sum_i c_i \max(0, d_i)]`, with
:math:`d_i` the signed distance of waypoint *i* past the stop line and :math:`\sum_i c_i = 1`
(default uniform 0.25; the release uses [0.4, 0.3, 0.2, 0.1], adds a bumper offset, clamps d to
[0, 5] m, squares it and counts yellow too — all available as options).

Stop sign (paper): :math:`P_{ss} = \mathbb{E}[\mathbb{1}_{stop} \max(v - \epsilon, 0)]`,
:math:`\epsilon` = 1.0 m/s.

Speed (paper): :math:`P_{sp} = \mathbb{E}[|\sin d\theta| \max(v - v_{lb}, 0)]`, :math:`v_{lb}` =
3.0 m/s; :math:`d\theta` is "the direction deviation between the current frame and the next frame".
In the ego frame the current heading is 0, and the heading at the next frame is the direction of
travel there, the direction of the segment :math:`w_0 \to w_1` (the same segment that defines *v*),
so :math:`d\theta = \operatorname{atan2}(w_{1,y} - w_{0,y},\, w_{1,x} - w_{0,x})` (``span="next"``).
The paper's formula has plain sin; its sign would reward fast right turns, so the magnitude is used
(as the release does). Options: ``span="horizon"`` uses the last segment (heading change over the
whole 2 s horizon, like the release, which uses the expert's heading change); heading from the
label waypoints instead of the prediction; and whether gradients flow through dθ (by default they
do not, so the penalty slows the car down in turns instead of straightening the predicted path —
the paper's stated intent, "slowing down when turning").
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import torch

from pcsg_bench.agents.config_dict import DictConfig

#: Traffic-light label values (``docs/contracts.md`` §Labels).
LIGHT_RED, LIGHT_YELLOW, LIGHT_GREEN, LIGHT_NONE = 0, 1, 2, 3

_REDUCTIONS = ("mean", "none")


def _check_waypoints(waypoints: torch.Tensor, min_points: int = 2) -> None:
    if waypoints.dim() != 3 or waypoints.shape[-1] != 2 or waypoints.shape[1] < min_points:
        raise ValueError(
            f"waypoints must have shape (B, T>={min_points}, 2), got {tuple(waypoints.shape)}"
        )


def _reduce(values: torch.Tensor, reduction: str) -> torch.Tensor:
    if reduction == "mean":
        return values.mean()
    if reduction == "none":
        return values
    raise ValueError(f"reduction must be one of {_REDUCTIONS}, got {reduction!r}")


def desired_speed(waypoints: torch.Tensor, dt: float = 0.5) -> torch.Tensor:
    """Desired speed v = ‖w1 − w0‖ / dt from the first two predicted waypoints.

    Args:
        waypoints: (B, T>=2, 2) predicted waypoints [m], ego frame.
        dt: Time between consecutive waypoints [s].

    Returns:
        (B,) speeds [m/s]. The norm is smoothed by 1e-12 under the root so its gradient stays
        finite when the two waypoints coincide.
    """
    _check_waypoints(waypoints)
    if not dt > 0:
        raise ValueError(f"dt must be > 0 s, got {dt}")
    d = waypoints[:, 1] - waypoints[:, 0]
    return torch.sqrt((d * d).sum(-1) + 1e-12) / dt


def stop_line_distance(
    waypoints: torch.Tensor, stop_line: torch.Tensor, offset: float = 0.0
) -> tuple[torch.Tensor, torch.Tensor]:
    """Signed distance of each waypoint past a stop line.

    The stop line is the infinite line through its two endpoints ``p_a, p_b``. Its unit normal
    ``n`` is oriented so that the ego origin lies on the negative side: ``d = n · (w − p_a)`` is
    negative before the line and positive beyond it (on the side away from the ego). When the
    origin is (numerically) on the line, the normal with positive x (forward) is used.

    Args:
        waypoints: (B, T, 2) [m], ego frame.
        stop_line: (B, 2, 2) endpoints [m], ego frame; rows of NaN when there is no line.
        offset: Added to every distance [m] (e.g. the release's front-bumper offset, so the
            penalty starts when the bumper rather than the reference point crosses).

    Returns:
        ``(d, valid)``: d (B, T) signed distances [m] (0 where invalid, with zero and finite
        gradient), valid (B,) bool, False where the line is missing (NaN) or degenerate.
    """
    _check_waypoints(waypoints, min_points=1)
    if stop_line.shape != (waypoints.shape[0], 2, 2):
        raise ValueError(
            f"stop_line must have shape (B, 2, 2) = {(waypoints.shape[0], 2, 2)}, "
            f"got {tuple(stop_line.shape)}"
        )
    line = stop_line.to(waypoints.dtype)
    seg = line[:, 1] - line[:, 0]
    length = torch.linalg.vector_norm(torch.nan_to_num(seg, nan=0.0), dim=-1)
    valid = torch.isfinite(line).all(dim=(1, 2)) & (length > 1e-6)
    # Replace invalid lines by a harmless dummy before any arithmetic: NaN anywhere in the graph
    # would turn the masked-out gradients into NaN (0 * NaN).
    dummy = torch.tensor([[1.0, 0.0], [1.0, 1.0]], dtype=line.dtype, device=line.device)
    line = torch.where(valid[:, None, None], line, dummy)
    p_a = line[:, 0]
    seg = line[:, 1] - p_a
    normal = torch.stack([seg[:, 1], -seg[:, 0]], dim=-1)
    normal = normal / torch.linalg.vector_norm(normal, dim=-1, keepdim=True)
    # Orientation: the origin (ego) must be on the negative side, i.e. n · (0 − p_a) < 0.
    side = (normal * p_a).sum(-1)
    sign = torch.where(side.abs() > 1e-6, torch.sign(side), torch.sign(normal[:, 0]))
    sign = torch.where(sign == 0, torch.ones_like(sign), sign)
    normal = normal * sign[:, None]
    d = ((waypoints - p_a[:, None, :]) * normal[:, None, :]).sum(-1) + offset
    d = torch.where(valid[:, None], d, torch.zeros_like(d))
    return d, valid


def red_light_penalty(
    waypoints: torch.Tensor,
    traffic_light: torch.Tensor,
    stop_line: torch.Tensor,
    weights: Sequence[float] = (0.25, 0.25, 0.25, 0.25),
    penalised_states: Sequence[int] = (LIGHT_RED,),
    squared: bool = False,
    max_distance: float | None = None,
    offset: float = 0.0,
    reduction: str = "mean",
) -> torch.Tensor:
    r"""Red-light penalty :math:`\mathbb{1}_{red} \sum_i c_i \max(0, d_i)`.

    Args:
        waypoints: (B, T, 2) predicted waypoints [m].
        traffic_light: (B,) light state labels (0 red, 1 yellow, 2 green, 3 none).
        stop_line: (B, 2, 2) stop-line endpoints [m], NaN rows when none (penalty 0 there).
        weights: c_i, one per waypoint (T of them); normalised to sum 1 (paper: Σ c_i = 1).
        penalised_states: Light states that count (paper: red only; release: red and yellow).
        squared: Square the clamped distance (release variant).
        max_distance: Clamp the distance to at most this [m] (release: 5); None = no clamp.
        offset: Added to the signed distances [m] (release: ego half-length 2.45 m).
        reduction: "mean" over the batch or "none" (per frame).

    Returns:
        Scalar (``mean``) or (B,) penalty [m] (or [m²] when squared).
    """
    d, valid = stop_line_distance(waypoints, stop_line, offset=offset)
    c = torch.as_tensor(weights, dtype=waypoints.dtype, device=waypoints.device)
    if c.dim() != 1 or c.numel() != waypoints.shape[1]:
        raise ValueError(
            f"red-light weights need one entry per waypoint ({waypoints.shape[1]}), got {c.numel()}"
        )
    if (c < 0).any() or not c.sum() > 0:
        raise ValueError(f"red-light weights must be >= 0 with a positive sum, got {list(weights)}")
    c = c / c.sum()
    if traffic_light.shape != (waypoints.shape[0],):
        raise ValueError(
            f"traffic_light must have shape (B,) = ({waypoints.shape[0]},), "
            f"got {tuple(traffic_light.shape)}"
        )
    states = torch.as_tensor(list(penalised_states), device=traffic_light.device)
    active = torch.isin(traffic_light.long(), states.long()) & valid
    past = torch.clamp(d, min=0.0)
    if max_distance is not None:
        past = torch.clamp(past, max=max_distance)
    if squared:
        past = past * past
    per_frame = (past * c).sum(-1) * active.to(waypoints.dtype)
    return _reduce(per_frame, reduction)


def stop_sign_penalty(
    waypoints: torch.Tensor,
    stop_sign: torch.Tensor,
    eps: float = 1.0,
    dt: float = 0.5,
    reduction: str = "mean",
) -> torch.Tensor:
    r"""Stop-sign penalty :math:`\mathbb{1}_{stop} \max(v - \epsilon, 0)`.

    Args:
        waypoints: (B, T>=2, 2) predicted waypoints [m].
        stop_sign: (B,) 1 inside an unserved stop zone, else 0.
        eps: Highest desired speed that passes [m/s].
        dt: Waypoint spacing [s].
        reduction: "mean" over the batch or "none".

    Returns:
        Scalar or (B,) penalty [m/s].
    """
    if stop_sign.shape != (waypoints.shape[0],):
        raise ValueError(
            f"stop_sign must have shape (B,) = ({waypoints.shape[0]},), got {tuple(stop_sign.shape)}"
        )
    v = desired_speed(waypoints, dt)
    per_frame = (stop_sign != 0).to(v.dtype) * torch.clamp(v - eps, min=0.0)
    return _reduce(per_frame, reduction)


def heading_change(waypoints: torch.Tensor, span: str = "next") -> torch.Tensor:
    """Heading change dθ relative to the ego's current heading (0 in the ego frame).

    Args:
        waypoints: (B, T>=2, 2) waypoints [m], ego frame (x forward, y left).
        span: ``"next"``: heading of segment w0→w1 (the paper's "current frame to next frame");
            ``"horizon"``: heading of the last segment w_{T−2}→w_{T−1} (over the whole horizon).

    Returns:
        (B,) angle [rad] in (−π, π], positive = to the left. A zero-length segment gives 0.
    """
    _check_waypoints(waypoints)
    if span == "next":
        seg = waypoints[:, 1] - waypoints[:, 0]
    elif span == "horizon":
        seg = waypoints[:, -1] - waypoints[:, -2]
    else:
        raise ValueError(f"heading span must be 'next' or 'horizon', got {span!r}")
    return torch.atan2(seg[:, 1], seg[:, 0])


def speed_penalty(
    waypoints: torch.Tensor,
    v_lb: float = 3.0,
    dt: float = 0.5,
    span: str = "next",
    heading_waypoints: torch.Tensor | None = None,
    heading_grad: bool = False,
    reduction: str = "mean",
) -> torch.Tensor:
    r"""Speed-in-turns penalty :math:`|\sin d\theta| \max(v - v_{lb}, 0)`.

    Args:
        waypoints: (B, T>=2, 2) predicted waypoints [m]; they give v (and dθ by default).
        v_lb: Speed lower bound below which nothing is penalised [m/s].
        dt: Waypoint spacing [s].
        span: Which segment defines dθ, see :func:`heading_change`.
        heading_waypoints: Take dθ from these (B, T, 2) waypoints instead (e.g. the labels,
            like the release); never differentiated.
        heading_grad: Let gradients flow through dθ of the prediction (default False: the
            penalty then only slows the car, it does not straighten the turn).
        reduction: "mean" over the batch or "none".

    Returns:
        Scalar or (B,) penalty [m/s].
    """
    v = desired_speed(waypoints, dt)
    if heading_waypoints is not None:
        if heading_waypoints.shape != waypoints.shape:
            raise ValueError(
                f"heading_waypoints must have the waypoints' shape {tuple(waypoints.shape)}, "
                f"got {tuple(heading_waypoints.shape)}"
            )
        dtheta = heading_change(heading_waypoints.detach().to(waypoints.dtype), span)
    else:
        dtheta = heading_change(waypoints if heading_grad else waypoints.detach(), span)
    per_frame = torch.abs(torch.sin(dtheta)) * torch.clamp(v - v_lb, min=0.0)
    return _reduce(per_frame, reduction)


@dataclass(frozen=True)
class PenaltyConfig(DictConfig):
    """Parameters of the three penalties (the λ weights live in the model/loss config).

    Attributes:
        dt: Time between predicted waypoints [s] (dataset spacing, 2 Hz).
        red_light_weights: c_i per waypoint [-], normalised to sum 1. Paper: uniform;
            release: (0.4, 0.3, 0.2, 0.1).
        red_light_states: Light labels that count as "red" [-]. Paper: (0,) red only;
            release: (0, 1) red and yellow.
        red_light_squared: Square the distance past the line (release) [bool].
        red_light_max_distance: Clamp the distance past the line [m]; None = no clamp
            (release: 5.0).
        red_light_offset: Added to the distance past the line [m] (release: 2.45, half the ego
            length, i.e. the front bumper).
        stop_eps: Highest desired speed that passes a stop sign [m/s] (paper ε; release 1.5).
        speed_lb: Speed lower bound of the speed penalty [m/s] (paper v_lb; release 2.5).
        heading_span: Segment defining dθ: "next" (w0→w1, paper) or "horizon" (last segment).
        heading_source: "pred" (predicted waypoints) or "label" (expert waypoints, release-like).
        heading_grad: Differentiate through dθ of the prediction [bool].
    """

    dt: float = 0.5
    red_light_weights: tuple[float, ...] = (0.25, 0.25, 0.25, 0.25)
    red_light_states: tuple[int, ...] = (LIGHT_RED,)
    red_light_squared: bool = False
    red_light_max_distance: float | None = None
    red_light_offset: float = 0.0
    stop_eps: float = 1.0
    speed_lb: float = 3.0
    heading_span: str = "next"
    heading_source: str = "pred"
    heading_grad: bool = False

    def __post_init__(self) -> None:
        # Frozen: normalise the sequences (lists from JSON) in place of assignment.
        object.__setattr__(
            self, "red_light_weights", tuple(float(c) for c in self.red_light_weights)
        )
        object.__setattr__(self, "red_light_states", tuple(int(s) for s in self.red_light_states))
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ValueError(f"PenaltyConfig.dt must be > 0 s, got {self.dt}")
        if not self.red_light_weights or any(c < 0 for c in self.red_light_weights):
            raise ValueError(
                f"PenaltyConfig.red_light_weights must be non-empty and >= 0, "
                f"got {self.red_light_weights}"
            )
        if not sum(self.red_light_weights) > 0:
            raise ValueError("PenaltyConfig.red_light_weights must have a positive sum")
        if not self.red_light_states or any(
            s not in (LIGHT_RED, LIGHT_YELLOW, LIGHT_GREEN, LIGHT_NONE)
            for s in self.red_light_states
        ):
            raise ValueError(
                f"PenaltyConfig.red_light_states must be light labels in 0..3, "
                f"got {self.red_light_states}"
            )
        if self.red_light_max_distance is not None and not self.red_light_max_distance > 0:
            raise ValueError(
                f"PenaltyConfig.red_light_max_distance must be > 0 m or None, "
                f"got {self.red_light_max_distance}"
            )
        for name in ("red_light_offset", "stop_eps", "speed_lb"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"PenaltyConfig.{name} must be finite")
        if self.stop_eps < 0 or self.speed_lb < 0:
            raise ValueError("PenaltyConfig.stop_eps and speed_lb must be >= 0 m/s")
        if self.heading_span not in ("next", "horizon"):
            raise ValueError(
                f"PenaltyConfig.heading_span must be 'next' or 'horizon', got {self.heading_span!r}"
            )
        if self.heading_source not in ("pred", "label"):
            raise ValueError(
                f"PenaltyConfig.heading_source must be 'pred' or 'label', "
                f"got {self.heading_source!r}"
            )

    @classmethod
    def release(cls) -> PenaltyConfig:
        """The released code's variant (weights, yellow counts, bumper offset, clamp, squared)."""
        return cls(
            red_light_weights=(0.4, 0.3, 0.2, 0.1),
            red_light_states=(LIGHT_RED, LIGHT_YELLOW),
            red_light_squared=True,
            red_light_max_distance=5.0,
            red_light_offset=2.45,
            stop_eps=1.5,
            speed_lb=2.5,
            heading_span="horizon",
            heading_source="label",
        )


def compute_penalties(
    waypoints: torch.Tensor, labels: Mapping[str, torch.Tensor], config: PenaltyConfig
) -> dict[str, torch.Tensor]:
    """All three penalties (batch means) from predictions and labels of ``docs/contracts.md``.

    Args:
        waypoints: (B, T, 2) predicted waypoints [m].
        labels: Needs ``traffic_light`` (B,), ``stop_line`` (B, 2, 2), ``stop_sign`` (B,), and
            ``waypoints`` (B, T, 2) when ``config.heading_source == "label"``.
        config: Penalty parameters.

    Returns:
        ``{"red_light": P_tl, "stop_sign": P_ss, "speed": P_sp}`` scalar tensors.

    Raises:
        KeyError: If a needed label is missing (the message names it).
    """
    for key in ("traffic_light", "stop_line", "stop_sign"):
        if key not in labels:
            raise KeyError(f"penalties need label {key!r}; labels have {sorted(labels)}")
    dev = waypoints.device
    heading_wp = None
    if config.heading_source == "label":
        if "waypoints" not in labels:
            raise KeyError("heading_source='label' needs label 'waypoints'")
        heading_wp = labels["waypoints"].to(dev)
    return {
        "red_light": red_light_penalty(
            waypoints,
            labels["traffic_light"].to(dev),
            labels["stop_line"].to(dev),
            weights=config.red_light_weights,
            penalised_states=config.red_light_states,
            squared=config.red_light_squared,
            max_distance=config.red_light_max_distance,
            offset=config.red_light_offset,
        ),
        "stop_sign": stop_sign_penalty(
            waypoints, labels["stop_sign"].to(dev), eps=config.stop_eps, dt=config.dt
        ),
        "speed": speed_penalty(
            waypoints,
            v_lb=config.speed_lb,
            dt=config.dt,
            span=config.heading_span,
            heading_waypoints=heading_wp,
            heading_grad=config.heading_grad,
        ),
    }

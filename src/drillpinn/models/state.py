"""Network 2 of the dual architecture: surface signals + scalars + M̂ → the field S(t, x) = (ω̂, τ̂).

Paper §2.3.2: a transformer encoder aggregates the sequence Y augmented with M̂ (from network 1)
into a representation of the well, which, combined with a representation of the requested
coordinates, gives the intensity, frequency and phase of a Fourier decomposition of the state.
Here: ``SurfaceEncoder`` over the same tokens as network 1 plus one token embedding M̂; its CLS
output z feeds ``FourierHead`` (modes + coordinate branch, see ``fourier.py``), which makes S a
C∞ function of (t/T, x/L) with exact derivatives.

Typical use in training::

    field = state_net.encode(surface, scalars, mu_hat)   # once per batch of wells
    values, d_dt, d_dx = field.with_derivatives(coords)  # physics residual points
    labels_hat = field(label_coords)                     # data-loss points
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

from torch import Tensor, nn

from drillpinn.models.encoder import EncoderConfig, SurfaceEncoder
from drillpinn.models.fourier import FourierHead, StateField
from drillpinn.models.local import LocalField, LocalHead, SurfaceLift, check_local_sizes
from drillpinn.models.parameter import N_FRICTION
from drillpinn.models.validation import require_float, require_int

HEADS = ("fourier", "local")


@dataclass(frozen=True)
class StateTransformerConfig(EncoderConfig):
    """Sizes of the state transformer: ``EncoderConfig`` fields plus its head's.

    Attributes:
        head: "local" (time-local decoder over a depth basis with exact boundary conditions,
            ``local.py``) or "fourier" (the paper's global Fourier head, ``fourier.py``).
            Configs saved before the local head existed have no key and mean "fourier".
        n_modes: Fourier modes M (frequencies shared by ω and τ, amplitude and phase per channel).
        coord_hidden: width of the coordinate branch (tanh MLP of (t, x)).
        coord_layers: hidden layers of the coordinate branch.
        max_freq_t: bound on the time frequencies, cycles per window (100 s window: 64 cycles
            = 0.64 Hz, a few harmonics of the ~7 s stick-slip period).
        max_freq_x: bound on |space frequency|, cycles per string length (a torsional wave at
            0.64 Hz is < 1 cycle over 4 km; the margin leaves room for friction profiles).
    """

    n_modes: int = 32
    coord_hidden: int = 64
    coord_layers: int = 2
    max_freq_t: float = 64.0
    max_freq_x: float = 4.0
    head: Literal["fourier", "local"] = "fourier"
    n_basis: int = 16
    knots_per_patch: int = 5
    trunk_hidden: int = 64
    trunk_layers: int = 2
    lift: SurfaceLift | None = None
    trunk_geometry: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.head not in HEADS:
            raise ValueError(
                f"StateTransformerConfig.head must be one of {', '.join(HEADS)}, got {self.head!r}"
            )
        if isinstance(self.lift, Mapping):  # read back from a saved estimator's JSON
            object.__setattr__(self, "lift", SurfaceLift(**self.lift))
        if self.head == "local" and not isinstance(self.lift, SurfaceLift):
            raise ValueError("StateTransformerConfig.lift is required by the local head")
        check_local_sizes(
            self, self.n_basis, self.knots_per_patch, self.trunk_hidden, self.trunk_layers
        )
        require_int(self, "n_modes", self.n_modes, 1)
        if not isinstance(self.trunk_geometry, bool):
            raise ValueError(
                f"StateTransformerConfig.trunk_geometry must be a bool, got {self.trunk_geometry!r}"
            )
        require_int(self, "coord_hidden", self.coord_hidden, 1)
        require_int(self, "coord_layers", self.coord_layers, 1)
        require_float(self, "max_freq_t", self.max_freq_t, 0.0, float("inf"), open_low=True)
        require_float(self, "max_freq_x", self.max_freq_x, 0.0, float("inf"), open_low=True)


class StateTransformer(nn.Module):
    """Estimate the normalised state field (ω̂, τ̂)(t, x) of each well."""

    def __init__(self, config: StateTransformerConfig) -> None:
        super().__init__()
        self.config = config
        self.encoder = SurfaceEncoder(config, n_context=N_FRICTION)
        if config.head == "local":
            assert config.lift is not None  # __post_init__
            self.head: nn.Module = LocalHead(
                d_model=config.d_model,
                n_basis=config.n_basis,
                knots_per_patch=config.knots_per_patch,
                patch_len=config.patch_len,
                seq_len=config.seq_len,
                trunk_hidden=config.trunk_hidden,
                trunk_layers=config.trunk_layers,
                lift=config.lift,
                n_condition=(config.n_scalars if config.trunk_geometry else 1) + 2,
            )
            return
        self.head = FourierHead(
            d_model=config.d_model,
            n_modes=config.n_modes,
            coord_hidden=config.coord_hidden,
            coord_layers=config.coord_layers,
            max_freq_t=config.max_freq_t,
            max_freq_x=config.max_freq_x,
        )

    def encode(self, surface: Tensor, scalars: Tensor, mu_hat: Tensor) -> StateField | LocalField:
        """Run the encoder once per well.

        Args:
            surface: (batch, seq_len, 2) normalised top-drive speed and motor torque.
            scalars: (batch, n_scalars) normalised known scalars.
            mu_hat: (batch, 2) normalised (μk, μs) estimate.

        Returns:
            The wells' field (``StateField`` or ``LocalField``: the same interface), to
            evaluate on any number of coordinates.
        """
        tokens = self.encoder(surface, scalars, context=mu_hat)
        if isinstance(self.head, LocalHead):
            patches = tokens[:, self.encoder.n_special :]  # (batch, n_patches, d_model)
            return self.head.field(patches, surface, scalars, mu_hat)
        latent = tokens[:, 0]  # CLS, (batch, d_model)
        return StateField(self.head, self.head.coefficients(latent))

    def forward(self, surface: Tensor, scalars: Tensor, mu_hat: Tensor, coords: Tensor) -> Tensor:
        """Args: as ``encode``; coords (batch or 1, points, 2) normalised (t/T, x/L).

        Returns:
            (batch, points, 2) normalised (ω̂, τ̂).
        """
        return self.encode(surface, scalars, mu_hat)(coords)

    def forward_with_derivatives(
        self, surface: Tensor, scalars: Tensor, mu_hat: Tensor, coords: Tensor
    ) -> tuple[Tensor, Tensor, Tensor]:
        """Args: as ``forward``.

        Returns:
            values, d_dt, d_dx: each (batch, points, 2); exact ∂S/∂(t/T) and ∂S/∂(x/L).
        """
        return self.encode(surface, scalars, mu_hat).with_derivatives(coords)

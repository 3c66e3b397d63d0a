"""The simulated world's sensor and contact models (``simulation.depth_noise``,
``camera_effects``, ``contact``, ``taxels``; docs/simulation.md)."""

from typing import Annotated, Literal

from pydantic import Field

from config.base import Section

PositiveFloat = Annotated[float, Field(gt=0)]


class DepthNoise(Section):
    """Depth noise of the simulated camera: sigma(z) = sigma_0 + k * z^2 (m)."""

    sigma_0_m: Annotated[float, Field(ge=0)] = 0.0012
    k_per_m: Annotated[float, Field(ge=0)] = 0.0015
    max_incidence_rad: PositiveFloat = 1.40
    specular_dropout_patches: Annotated[int, Field(ge=0)] = 6


class CameraEffects(Section):
    """Depth-camera effects of the simulated Azure Kinect beyond ``DepthNoise`` (docs/simulation.md).

    ``ideal`` switches every effect here off (one ray per pixel, no bias, no mask) for debugging.
    """

    ideal: bool = False
    sub_rays: Annotated[int, Field(ge=1, le=4)] = 2  # per pixel side: 2 -> 4 sub-rays mixed per pixel
    edge_jump_m: PositiveFloat = 0.02  # sub-ray depth spread that makes a mixed (flying) pixel
    edge_invalidation: Annotated[float, Field(ge=0, le=1)] = 0.7  # share of mixed pixels the sensor invalidates
    concave_bias_m: Annotated[float, Field(ge=0)] = 0.004  # multipath: extra depth in concavities (corners, cups)
    specular_bias_m: Annotated[float, Field(ge=0)] = 0.015  # multipath on specular surfaces: wrong depth, not a hole
    specular_bias_patches: Annotated[int, Field(ge=0)] = 4  # discs of wrong depth per capture on specular surfaces
    albedo_noise_gain: Annotated[float, Field(ge=0)] = 1.0  # sigma *= 1 + gain * (1 - albedo * cos(incidence))
    weak_return: Annotated[float, Field(ge=0, le=1)] = 0.06  # albedo * cos(incidence) below this reads 0 (weak IR)
    systematic_sigma_m: Annotated[float, Field(ge=0)] = 0.002  # per-capture offset, plus systematic_per_m * z
    systematic_per_m: Annotated[float, Field(ge=0)] = 0.001  # 0.1 % of distance
    warmup_offset_m: Annotated[float, Field(ge=0)] = 0.003  # extra depth at power-up, decaying
    warmup_tau_s: PositiveFloat = 900.0  # decay constant of the warm-up offset (settled after ~45 min)
    warmed_up_s: Annotated[float, Field(ge=0)] = 3600.0  # camera on this long when the simulation starts
    illumination_radius: PositiveFloat = 1.05  # WFOV illumination circle: radius as a fraction of the half-width
    transparent_background: Annotated[float, Field(ge=0, le=1)] = 0.4  # glass pixels reading what lies behind
    transparent_mixed: Annotated[float, Field(ge=0, le=1)] = 0.2  # glass pixels reading a glass/background mix


class ContactModel(Section):
    """Contact between the simulated arms, the gripper and the world (docs/simulation.md)."""

    stiffness_n_per_m: PositiveFloat = 20000.0  # arm + object structure: 2.5 mm of penetration -> 50 N
    ur5_protective_stop_force_n: PositiveFloat = 50.0  # CB3's lowest configurable force limit
    panda_collision_force_n: PositiveFloat = 20.0  # Franka's example collision thresholds (20-25 N)
    pad_stiffness_n_per_m: PositiveFloat = 8000.0  # a finger pad's compliance (whole pad)
    table_friction: Annotated[float, Field(gt=0)] = 0.4  # object on table
    pad_friction: Annotated[float, Field(gt=0)] = 0.8  # silicone pad on object
    object_density_kg_m3: PositiveFloat = 1000.0  # of each part's solid volume (filled containers: water)
    check_step_rad: PositiveFloat = 0.01  # blocking moves are contact-checked at this joint step
    # The UR's TCP force estimate (actual_TCP_force) as the simulated controllers report it: per-axis
    # noise (N, std) and a fixed offset of this size (N) in a seeded direction (a payload error).
    ur5_force_noise_n: Annotated[float, Field(ge=0)] = 2.0
    ur5_force_offset_n: Annotated[float, Field(ge=0)] = 5.0


class TaxelModel(Section):
    """The simulated taxels' force model (docs/simulation.md)."""

    saturation_n: dict[Literal["xela", "contactile"], PositiveFloat] = {"xela": 3.0, "contactile": 15.0}
    kernel_sigma_m: PositiveFloat = 0.0025  # the elastomer spreads a load over neighbouring taxels
    sample_pitch_m: PositiveFloat = 0.002  # pad surface sampling for the kernel (finer than its sigma)
    baseline_sigma: dict[Literal["xela", "contactile"], Annotated[float, Field(ge=0)]] = {
        "xela": 400.0, "contactile": 0.05}  # per-taxel rest offset (XELA counts, Contactile N)
    drift_per_sqrt_s: dict[Literal["xela", "contactile"], Annotated[float, Field(ge=0)]] = {
        "xela": 2.0, "contactile": 0.002}  # random-walk drift of the rest value

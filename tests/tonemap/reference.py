#!/usr/bin/env python3
"""Spot values of the tone curves, evaluated independently of prtracer (float64, numpy), by
transcribing the reference shaders; src/display.rs's tests paste these numbers.

- ACES: three.js ACESFilmicToneMapping (src/renderers/shaders/ShaderChunk/
  tonemapping_pars_fragment.glsl.js): Stephen Hill's RRT+ODT fit (ltc_code ltc_blit.fs,
  BakingLab ACES.hlsl) with three.js's 1/0.6 pre-scale.
- AgX: three.js AgXToneMapping (same file; Filament's implementation of Blender's AgX in Rec.2020,
  with the 6th-order sigmoid fit of the iolite "minimal AgX implementation").
- Khronos PBR Neutral: KhronosGroup/ToneMapping PBR_Neutral/pbrNeutral.glsl.

GLSL's mat3(a, b, c) takes columns, hence the transposes. Run: python3 tests/tonemap/reference.py
"""
import numpy as np


def cols(*c):
    return np.array(c, dtype=np.float64).T


ACES_IN = cols((0.59719, 0.07600, 0.02840), (0.35458, 0.90834, 0.13383), (0.04823, 0.01566, 0.83777))
ACES_OUT = cols((1.60475, -0.10208, -0.00327), (-0.53108, 1.10813, -0.07276), (-0.07367, -0.00605, 1.07602))


def aces(c):
    v = ACES_IN @ (np.asarray(c, dtype=np.float64) / 0.6)
    a = v * (v + 0.0245786) - 0.000090537
    b = v * (0.983729 * v + 0.4329510) + 0.238081
    return np.clip(ACES_OUT @ (a / b), 0.0, 1.0)


REC2020_TO_SRGB = cols((1.6605, -0.1246, -0.0182), (-0.5876, 1.1329, -0.1006), (-0.0728, -0.0083, 1.1187))
SRGB_TO_REC2020 = cols((0.6274, 0.0691, 0.0164), (0.3293, 0.9195, 0.0880), (0.0433, 0.0113, 0.8956))
AGX_INSET = cols(
    (0.856627153315983, 0.137318972929847, 0.11189821299995),
    (0.0951212405381588, 0.761241990602591, 0.0767994186031903),
    (0.0482516061458583, 0.101439036467562, 0.811302368396859),
)
AGX_OUTSET = cols(
    (1.1271005818144368, -0.1413297634984383, -0.14132976349843826),
    (-0.11060664309660323, 1.157823702216272, -0.11060664309660294),
    (-0.016493938717834573, -0.016493938717834257, 1.2519364065950405),
)
AGX_MIN_EV, AGX_MAX_EV = -12.47393, 4.026069


def agx(c):
    v = AGX_INSET @ (SRGB_TO_REC2020 @ np.asarray(c, dtype=np.float64))
    v = np.log2(np.maximum(v, 1e-10))
    x = np.clip((v - AGX_MIN_EV) / (AGX_MAX_EV - AGX_MIN_EV), 0.0, 1.0)
    x2 = x * x
    x4 = x2 * x2
    v = 15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.00232
    v = AGX_OUTSET @ v
    v = np.power(np.maximum(v, 0.0), 2.2)
    return np.clip(REC2020_TO_SRGB @ v, 0.0, 1.0)


def neutral(c):
    c = np.asarray(c, dtype=np.float64)
    ks, kd = 0.8 - 0.04, 0.15
    x = c.min()
    offset = x - 6.25 * x * x if x < 0.08 else 0.04
    c = c - offset
    peak = c.max()
    if peak < ks:
        return c
    d = 1.0 - ks
    new_peak = 1.0 - d * d / (peak + d - ks)
    c = c * (new_peak / peak)
    g = 1.0 - 1.0 / (kd * (peak - new_peak) + 1.0)
    return c * (1.0 - g) + new_peak * g


if __name__ == "__main__":
    inputs = [(0.18, 0.18, 0.18), (1.0, 1.0, 1.0), (4.0, 2.0, 0.5), (0.05, 0.3, 0.9), (100.0, 10.0, 1.0)]
    for name, f in [("aces", aces), ("agx", agx), ("neutral", neutral)]:
        for c in inputs:
            print(f"{name} {c} -> [{', '.join(f'{v:.7}' for v in f(c))}]")
        print(f"{name} black -> {f((0.0, 0.0, 0.0))}")

"""Test configuration.

float64 is enabled for the test session (the acceptance checks are stated in
float64); tests that check float32 behaviour build float32 arrays explicitly.
The library itself never enables float64 globally: benchmarks run in float32.
"""

import jax

jax.config.update("jax_enable_x64", True)

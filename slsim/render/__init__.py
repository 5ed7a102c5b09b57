"""Mitsuba 3 spectral rendering: one photo-electron-rate pass per light.

Mitsuba is imported only here, and only when a function runs:
:func:`slsim.render.variant.ensure_variant` picks the variant once
(``cuda_ad_spectral`` on a GPU, else ``llvm_ad_spectral`` when libLLVM
works, else ``scalar_spectral`` with a warning).
"""

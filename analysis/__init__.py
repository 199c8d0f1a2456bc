"""Example -> descriptor: the analysis stage of Gilet & Dischler 2010 (section 3).

``analyze(image_or_path)`` returns a :class:`mi_gabor.descriptor.Descriptor`;
``analyze_with_details`` also returns the intermediate arrays and per-stage timings
(:class:`AnalysisResult`), which :func:`mi_gabor.analysis.report.write_report` draws as the
paper's Figure 2; both take one :class:`AnalysisOptions`. One module per step:
``color_pca``, ``power_spectrum``, ``cosine_waves``, ``quantize``, ``ellipse_fit``,
``blob_selection``, ``residual_floor``, ``ellipse_to_gabor``, ``energy_weights``,
``weight_relaxation``, ``histogram_map``; ``channel_analysis`` chains the per-channel
steps and ``pipeline`` the whole. The default ``method="spectral"`` replaces the
relaxation by a joint fit of every noise to the whole spectrum: ``spectral_model`` (the
closed-form spectrum of a descriptor), ``spectral_fit`` and ``spectral_descriptor``.
``method="sampled"`` keeps only the cosines and fits one sampled-frequency noise per
channel instead (``sampled_spectrum``; Galerne et al. 2012).
"""

from .channel_analysis import ChannelAnalysis
from .options import AnalysisOptions
from .pipeline import AnalysisResult, analyze, analyze_with_details

__all__ = [
    "AnalysisOptions",
    "AnalysisResult",
    "ChannelAnalysis",
    "analyze",
    "analyze_with_details",
]

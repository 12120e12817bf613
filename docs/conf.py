"""Sphinx configuration of the sklearn_kbm documentation."""

import os
import sys
import warnings

sys.path.insert(0, os.path.abspath(".."))
import sklearn_kbm  # noqa: E402

project = "sklearn_kbm"
author = "sklearn_kbm developers"
release = sklearn_kbm.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.doctest",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
]

autosummary_generate = True
# scikit-learn's generated metadata-routing methods and the inherited ``score``
# cite scikit-learn's own glossary, which this site does not have
autodoc_default_options = {
    "members": True,
    # the package's own mixins (components, forward dynamics, the shared
    # fit and predict of the KBM regressors) are documented with each class;
    # what comes from scikit-learn is not
    "inherited-members": ",".join(
        [
            "BaseEstimator",
            "RegressorMixin",
            "TransformerMixin",
            "MultiOutputMixin",
            "GaussianProcessRegressor",
            "_MetadataRequester",
            "ReprHTMLMixin",
            "_HTMLDocumentationLinkMixin",
            "_SetOutputMixin",
            "object",
        ]
    ),
    "exclude-members": ",".join(
        ["score", "set_output", "set_params", "get_params", "get_metadata_routing"]
        + [
            f"set_{m}_request"
            for m in ("fit", "partial_fit", "predict", "score", "transform")
        ]
    ),
}
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
templates_path = ["_templates"]
exclude_patterns = ["_build", "auto_examples/*.ipynb", "auto_examples/*.py"]

sphinx_gallery_conf = {
    "examples_dirs": "../examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "pydata_sphinx_theme"
html_title = "sklearn_kbm"
html_static_path = []

# the gallery runs matplotlib without a screen
os.environ.setdefault("MPLBACKEND", "Agg")
warnings.filterwarnings(
    "ignore", category=UserWarning, message="Matplotlib is currently using agg"
)

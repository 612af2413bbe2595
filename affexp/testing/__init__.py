"""Conformance checks for plugin authors (ours and third parties').

Each ``check_*`` takes an instance (or, for estimators, an unfitted instance) and raises
``AssertionError`` with a message saying which rule of the protocol it breaks. Run them
in your plugin's own tests::

    from affexp.testing import check_clusterer
    def test_my_clusterer():
        check_clusterer(MyClusterer(k=3))
"""

from affexp.testing.features import check_feature_extractor
from affexp.testing.learning import check_classifier, check_clusterer
from affexp.testing.planning import check_search_strategy
from affexp.testing.simulators import check_simulator

__all__ = [
    "check_classifier",
    "check_clusterer",
    "check_feature_extractor",
    "check_search_strategy",
    "check_simulator",
]

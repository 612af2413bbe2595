"""The learning phase (thesis 6.2): relation instances -> affordances.

One module per question: which effect features an action changes (:mod:`.relevance`),
how effects are compared (:mod:`.weighting`), how effect classes form (:mod:`.kmeans`,
:mod:`.prototypes`), which entity features matter (:mod:`.relieff`), what predicts the
class (:mod:`.classifiers`, :mod:`.evaluation`), and the result (:mod:`.model`), put
together by :func:`~affexp.learning.fit.fit_affordance_model`.
"""

from affexp.learning.fit import fit_affordance_model
from affexp.learning.kmeans import KMeans
from affexp.learning.model import ActionModel, ActionPrediction, AffordanceModel
from affexp.learning.relieff import ReliefF, relieff_weights
from affexp.learning.settings import LearnSettings

__all__ = ["ActionModel", "ActionPrediction", "AffordanceModel", "KMeans", "LearnSettings", "ReliefF",
           "fit_affordance_model", "relieff_weights"]

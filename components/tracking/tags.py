"""Tags that tie a study's MLflow runs together (no torch needed to read them: ``pipeline.ui``)."""

#: MLflow's tag that nests a run under another in the UI, and a run's description (Markdown).
PARENT_TAG, NOTE_TAG = "mlflow.parentRunId", "mlflow.note.content"
#: A run's part in a study (``parent``, ``train``, ``trial``), and the parent's compare-view link.
ROLE_TAG, COMPARE_TAG = "study_role", "study.compare_url"
#: The parent's extra runs-table columns (JSON list: what the study varies, e.g. ``params.`shaping.base```).
COLUMNS_TAG = "study.columns"
#: The longest tag value MLflow stores (``mlflow.utils.validation.MAX_TAG_VAL_LENGTH``).
MAX_TAG = 8000

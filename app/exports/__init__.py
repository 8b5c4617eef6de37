"""Schedule exports for a factory MES: B2MML ``OperationsSchedule`` XML and CSV.

Pure conversions of the stored schedule JSON (and the plan JSON, for arm and tool names) into
documents with absolute times; no web or database code, so the routes stay thin.
"""

"""The pipeline's stages, one module each (`simulate`, `split`, `train`, `evaluate`, `tune`).

`stages/<name>.py` imports only `drillpinn.pipeline.<name>`, so the static import closure of
each stage script is what that stage really runs, and `dvc.yaml` lists exactly that closure as
the stage's code deps (a test keeps the two equal). Keep this file free of imports: every stage
imports it.
"""

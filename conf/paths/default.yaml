# Relative paths are relative to the repository root.
data_dir: data
figures_dir: figures
notebooks_dir: notebooks
committed_dir: data/committed   # results of long profiles kept in git (README "Committed results")

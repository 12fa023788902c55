# Relative paths are relative to the repository root.
data_dir: data
figures_dir: figures
notebooks_dir: notebooks

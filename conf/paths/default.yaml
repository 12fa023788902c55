# Relative paths are relative to the repository root.
data_dir: data
# Each profile's figures go to their own folder, so a notebook run alone on another profile never
# replaces the committed quick-profile figures: quick -> figures/, paper -> figures/paper/,
# any other (tiny, your own) -> figures/<profile name>/ (git-ignored: .gitignore ignores every
# folder under figures/ but paper/).
figures_dir: ${oc.select:paths.figures_dir_of_profile.${profile.name},figures/${profile.name}}
figures_dir_of_profile:
  quick: figures
  paper: figures/paper
notebooks_dir: notebooks
committed_dir: data/committed   # results of long profiles kept in git (README "Committed results")

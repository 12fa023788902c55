# python -m aiotlib.experiments.sweep -m figure=coverage_vs_density shard=0,1 n_shards=2 [profile=quick] [k=v ...]
#        [hydra/launcher=joblib|submitit_local|submitit_slurm] [hydra.launcher.<field>=...]
# then:  python -m aiotlib.experiments.run_figures profile=quick figures=[coverage_vs_density] [k=v ...]
# (or `make sweep FIGURE=... PROFILE=... JOBS=... LAUNCHER=...`, which runs both).
#
# The driver's config (figures.yaml) plus which figure and which shard to compute. Pass the sweep
# the same profile and overrides as the driver: both then resolve the same results key, and the
# driver only assembles the parts the jobs wrote.
#
# Launchers (Hydra plugins; their fields are in hydra_plugins/hydra_*_launcher/config.py):
#   basic (default)  the jobs one after another in this process
#   joblib           local processes (loky); n_jobs: -1 = one per CPU core, at most one per job
#   submitit_local   local processes through submitit, the code path of a SLURM run
#   submitit_slurm   one SLURM array task per job; useful fields (hydra.launcher.<field>=...):
#                      partition (null: the cluster's default), timeout_min (60; a job past it is
#                      killed, finished parts are kept: rerun to resume), cpus_per_task (1 is
#                      enough: a job is one process), mem_gb (null: the partition's default),
#                      array_parallelism (256 jobs at once), account, qos, setup (shell lines)
#   submitit_folder (both submitit launchers): its pickles and logs, under hydra.sweep.dir below.
defaults:
  - figures
  - figure: coverage_vs_density   # figure=<name> selects the figure; its parameters stay under
  - _self_                        # figure_configs.<name>.* (override them there, as for the driver)

shard: 0          # this job computes the parts whose index (in part_params order) % n_shards == shard
n_shards: 1
progress: true    # a progress bar per job (on stderr)

hydra:
  job:
    chdir: false  # paths in the config are relative to the repository root, not the cwd
  run:            # Hydra's own files (config, log) go under <data_dir>/hydra/, which git ignores
    dir: ${aiot.repo_path:${paths.data_dir}}/hydra/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${aiot.repo_path:${paths.data_dir}}/hydra/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}-${figure.name}-shard${shard}of${n_shards}

"""`quadtrav cluster`: Dask workers on a batch system, one single-threaded worker per core."""

from typer.testing import CliRunner

from quadtrav.cli import app


def test_slurm_job_script_runs_one_single_threaded_worker_per_core():
    result = CliRunner().invoke(app, ["cluster", "slurm", "--cores", "8", "--queue", "cpu",
                                      "--walltime", "01:30:00", "--show-script"])
    assert result.exit_code == 0, result.output
    assert "#SBATCH -p cpu" in result.output and "#SBATCH --cpus-per-task=8" in result.output
    assert "#SBATCH -t 01:30:00" in result.output
    worker = next(line for line in result.output.splitlines() if "dask_worker" in line)
    assert "--nworkers 8" in worker and "--nthreads 1" in worker


def test_pbs_job_script_asks_for_the_cores():
    result = CliRunner().invoke(app, ["cluster", "pbs", "--cores", "4", "--show-script"])
    assert result.exit_code == 0, result.output
    assert "#PBS" in result.output and "--nworkers 4" in result.output


def test_an_unknown_batch_system_is_one_error_line():
    result = CliRunner().invoke(app, ["cluster", "lsf", "--show-script"])
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        "error: quadtrav cluster: unknown batch system 'lsf' (known: slurm, pbs)"]

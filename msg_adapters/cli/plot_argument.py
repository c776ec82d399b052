"""The `--plot` argument of the review commands, checked before anything is read."""

from clutch_sim.config.params_file import ConfigFileError


def check_plot_argument(path: str | None) -> None:
    """Refuse a `--plot` path whose extension names no image format we write, as a user
    error (one line, exit 2); nothing to check without one."""
    if not path:
        return
    from clutch_sim.analysis.review_plot import check_image_path  # matplotlib: 0.6 s

    try:
        check_image_path(path)
    except ValueError as error:
        raise ConfigFileError(f"--plot {error}") from None

"""``afvnn layers``: the four layers of one frame as panels, for papers and slides."""

from __future__ import annotations

import click

from afvnn_cli.atomic import atomic_write, check_writable
from afvnn_cli.avcdm.direction import block_centres
from afvnn_cli.cli.model_options import model_options
from afvnn_cli.errors import VideoError
from afvnn_cli.layers import layer_images
from afvnn_cli.models import build_models
from afvnn_cli.models.afvnn import AFVNNModel
from afvnn_cli.video import VideoSource

TITLES = {"retina": "retina (input, gray level)", "lamina": "lamina: LMC x, 128 + 127x",
          "medulla": "medulla: M, 128 + 508M", "direction": "direction: {} blocks (X_lobh, X_lobv)"}


@click.command()
@click.argument("source")
@model_options
@click.option("--frame", "frame_index", type=click.IntRange(min=0), required=True,
              help="0-based frame number.")
@click.option("--png", "png_path", type=click.Path(dir_okay=False), required=True,
              help="The PNG to write: four panels (retina, lamina, medulla, direction).")
def layers(source: str, model_names: list[str], tables: dict, frame_index: int,
           png_path: str) -> None:
    """Draw AFVNN's layers at frame --frame of SOURCE, with fixed 8-bit mappings (docs/model.md)."""
    check_writable(png_path)
    (model,) = build_models(["afvnn"], tables)
    assert isinstance(model, AFVNNModel)
    video = VideoSource(source, model.frame_size)
    model.set_frame_rate(video.fps)  # the network detect runs: its clock, its retina
    images = None
    for frame in video:
        model.step(frame.gray[None])
        if frame.index == frame_index:
            images = layer_images(model, frame.gray)
            break
    video.close()
    if images is None:
        raise VideoError(f"{video.name} has no frame {frame_index}")
    blocks = len(block_centres(*images["medulla"].shape))
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 3.4), dpi=100)
    FigureCanvasAgg(fig)
    for ax, (name, image) in zip(fig.subplots(1, 4), images.items(), strict=True):
        if image.ndim == 3:
            ax.imshow(image[:, :, ::-1], interpolation="nearest")
        else:
            ax.imshow(image, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
        ax.set_title(TITLES[name].format(blocks), fontsize=9)
        ax.set_axis_off()
    fig.suptitle(f"{video.name}, frame {frame_index}", fontsize=10)
    with atomic_write(png_path, "wb") as f:
        fig.savefig(f, format="png", dpi=100)
    click.echo(f"wrote {png_path}")

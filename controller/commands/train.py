"""``cell train reconstruction``: train the shape-completion network on simulated shapes.

``cell train reconstruction [--category all|C[,C]] [--epochs E] [--seed S] [--out FILE]``
shows a progress bar with the loss, writes FILE (checkpoint with config, seed,
data-generator version and final validation Chamfer), FILE.csv (loss per epoch)
and FILE.png (loss plot). Default FILE: the shipped checkpoint path.
"""

import shlex
import sys


def cmd_train_reconstruction(args) -> int:
    from controller.reconstruction_training import parse_categories, run_training
    from perception.reconstruction.checkpoint import SHIPPED

    out = args.out or str(SHIPPED)
    run = run_training(parse_categories(args.category), out, epochs=args.epochs, seed=args.seed,
                       steps_per_epoch=args.steps_per_epoch, batch_size=args.batch_size,
                       pool_size=args.pool_size, threads=args.threads, progress=not args.quiet,
                       command="cell " + shlex.join(sys.argv[1:]))
    print(f"checkpoint {run.checkpoint}  (validation CD {run.val_cd_cm:.3f} cm, {run.seconds / 60:.1f} min)\n"
          f"loss log {run.log_csv}\nloss plot {run.plot_png}")
    return 0


def register(subparsers) -> None:
    train = subparsers.add_parser("train", help="train networks").add_subparsers(dest="train_command",
                                                                                  required=True)
    p = train.add_parser("reconstruction", help="the shape-completion network (docs/reconstruction.md)")
    p.add_argument("--category", default="all", help="'all' (one network, category embedding) or a comma list")
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--seed", type=int, default=0, help="instances, batches and weights all follow it")
    p.add_argument("--out", default=None, help="checkpoint file (default: the shipped one)")
    p.add_argument("--steps-per-epoch", type=int, default=250)
    p.add_argument("--batch-size", type=int, default=16)
    p.add_argument("--pool-size", type=int, default=64, help="instances per category held at once")
    p.add_argument("--threads", type=int, default=2, help="torch CPU threads")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train_reconstruction)

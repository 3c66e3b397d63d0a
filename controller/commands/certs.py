"""``cell certs``: the cell CA and certificates for the supervisor, the Panda bridge, operators and viewers."""

from pathlib import Path


def _names(text: str) -> list[str]:
    return [n.strip() for n in text.split(",") if n.strip()]


def _cmd_certs(args) -> int:
    from controller.operating.certs import config_snippet, make_cell_certs

    certs = make_cell_certs(Path(args.out), cell_id=args.cell, operators=_names(args.operators),
                            viewers=_names(args.viewers), hosts=_names(args.hosts), days=args.days, force=args.force)
    print(f"cell CA and certificates in {certs.directory} (keys mode 0600; keep ca.key off the stations):")
    for role, names in certs.issued.items():
        for name, (cert, key) in names.items():
            print(f"  {role:10s} CN={name:12s} {cert.name}, {key.name}")
    print("\nThe supervisor's config:\n")
    print(config_snippet(certs, cell_id=args.cell, listen=f"tls/{_names(args.hosts)[0]}:7460"))
    print("The Panda bridge: panda.tls_root_ca / tls_certificate / tls_private_key = ca.pem, bridge.pem, bridge.key.")
    print("A station: cell status --endpoint tls/HOST:7460 --ca ca.pem --cert operator-NAME.pem --key operator-NAME.key")
    return 0


def register(sub) -> None:
    p = sub.add_parser("certs", help="make the cell CA and certificates (supervisor, bridge, operators, viewers)")
    p.add_argument("--out", required=True, help="directory to write the PEM files to")
    p.add_argument("--cell", default="seed-cell", help="cell id (the certificates' organisation)")
    p.add_argument("--operators", default="operator", help="comma-separated operator names (certificate CNs)")
    p.add_argument("--viewers", default="viewer", help="comma-separated viewer names (certificate CNs)")
    p.add_argument("--hosts", default="localhost,127.0.0.1",
                   help="comma-separated host names / IPs the supervisor and bridge are reached by")
    p.add_argument("--days", type=int, default=365, help="validity in days")
    p.add_argument("--force", action="store_true", help="replace an existing CA in --out")
    p.set_defaults(func=_cmd_certs)

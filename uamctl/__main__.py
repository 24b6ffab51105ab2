from uamctl.cli.main import main

raise SystemExit(main())

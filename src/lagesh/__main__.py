from lagesh.cli.main import main

raise SystemExit(main())

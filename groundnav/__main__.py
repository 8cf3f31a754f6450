from groundnav.cli import main

raise SystemExit(main())

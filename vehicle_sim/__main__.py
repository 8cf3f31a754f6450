from vehicle_sim.cli import main

raise SystemExit(main())

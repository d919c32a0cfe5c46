from eigenbody.cli import main

raise SystemExit(main())

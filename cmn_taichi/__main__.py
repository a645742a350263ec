from cmn_taichi.cli import main

raise SystemExit(main())

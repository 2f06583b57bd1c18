# Benchmarks: `meson test -C build --benchmark` prints their figures. Built when their file exists.
benches = ['frf', 'lsce', 'tire', 'tire_fit', 'diagnose']
foreach b : benches
  src = 'bench_' + b + '.c'
  if fs.exists(src)
    benchmark(b, executable('bench_' + b, src, dependencies: [ema_private_dep]),
      timeout: 900, env: test_env)
  endif
endforeach

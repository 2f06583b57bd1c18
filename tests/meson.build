# One cmocka program per library module, plus end-to-end CLI tests (shell scripts in cli/) and the
# bad-input catalogue. Every test is listed here explicitly: a listed file that is missing fails
# the build (files() checks that it exists), and no test is dropped without a word.
# An independent virtual hammer test of the continuous tire (closed form, no libema): data that
# `ema simulate` did not make (gen/ringgen.c; `ringgen --help`).
ringgen = executable('ringgen', 'gen/ringgen.c', dependencies: [sndfile_dep, fftw_dep, m_dep])
test_env = environment()
test_env.set('EMA_RINGGEN', ringgen.full_path())
test_env.set('CMOCKA_MESSAGE_OUTPUT', 'TAP')
test_env.set('EMA_TEST_DATA', meson.current_source_dir() / 'data')
test_env.set('EMA_SOURCE_ROOT', meson.project_source_root())
test_env.set('EMA_BIN', ema_exe.full_path())

cmocka_dep = dependency('cmocka')
unit_tests = {
  # name: [suites, timeout_s]
  'status': [['unit'], 30],
  'io': [['unit'], 30],
  'campaign': [['unit'], 60],
  'recording': [['unit'], 60],
  'hits': [['unit'], 30],
  'window': [['unit'], 30],
  'frf': [['unit'], 120],
  'frf_real': [['real-data'], 120],
  'uff': [['unit', 'real-data'], 120],
  'modes': [['unit'], 60],
  'screen': [['unit', 'real-data'], 120],
  'identify': [['unit'], 300],
  'frfset': [['unit'], 30],
  'stab': [['unit'], 30],
  'lsfd': [['unit'], 30],
  'lsce': [['unit'], 300],
  'plscf': [['unit'], 300],
  'wavenumber': [['unit'], 120],
  'lsce_real': [['real-data'], 300],
  'lsce_ring': [['chain'], 900],
  'synth': [['unit'], 120],
  'mac': [['unit'], 60],
  'tire': [['unit'], 300],
  'tire_fit': [['unit'], 600],
  'simulate': [['unit'], 300],
  'diagnose': [['unit'], 600],
  'tire_damping': [['unit'], 300],
  'plot': [['unit'], 120],
}
foreach name, spec : unit_tests
  exe = executable('test_' + name, files('test_' + name + '.c'),
    dependencies: [ema_private_dep, cmocka_dep])
  test(name, exe, suite: spec[0], timeout: spec[1], protocol: 'tap', env: test_env)
endforeach

# End-to-end tests of the `ema` command: each cli/<name>.sh runs the built tool. They print their
# TAP plan last; cli/run-tap.sh fails a script that stops before it (meson alone would not).
sh = find_program('bash')
run_tap = files('cli/run-tap.sh')
cli_tests = {
  'cli-basic': [['cli'], 60],
  'cli-frf': [['cli'], 300],
  'cli-modes': [['cli'], 300],
  'cli-modes-ring': [['cli'], 300],
  'cli-modes-timing': [['cli'], 300],
  'chain-modes-ring': [['chain'], 900],
  'cli-mac': [['cli'], 120],
  'cli-uff': [['cli'], 120],
  'cli-mac-split': [['cli'], 120],
  'cli-install': [['cli'], 120],
  'cli-tire': [['cli'], 600],
  'cli-tire-fit': [['cli'], 120],
  'chain-tire': [['chain'], 900],
  'cli-diagnose': [['chain'], 900],
  'cli-damping': [['cli'], 300],
  'chain-damping': [['chain'], 900],
  'cli-mac-chain': [['chain'], 300],
  'chain-ringgen': [['chain'], 300],
  'cli-report': [['cli'], 900],
  'cli-interrupt': [['cli'], 120],
}
foreach name, spec : cli_tests
  test(name, sh, args: [run_tap, files('cli' / name + '.sh')], suite: spec[0],
    timeout: spec[1], protocol: 'tap', env: test_env, depends: [ema_exe, ringgen])
endforeach
# `meson test --setup valgrind --suite cli --suite bad-input`: every `ema` run of the CLI scripts
# under memcheck ($EMA_WRAPPER); any error or leak makes valgrind exit 99, which fails the case.
add_test_setup('valgrind', timeout_multiplier: 20, env: {'EMA_WRAPPER': ' '.join([
  'valgrind', '-q', '--error-exitcode=99', '--leak-check=full',
  '--show-leak-kinds=definite,indirect', '--errors-for-leak-kinds=definite,indirect',
  '--suppressions=' + meson.current_source_dir() / 'valgrind.supp'])})
mkwav = executable('mkwav', files('bad-input/mkwav.c'), dependencies: [sndfile_dep, m_dep])
test('bad-input', sh, args: [run_tap, files('bad-input/run.sh'), mkwav.full_path()],
  suite: ['bad-input'], timeout: 600, protocol: 'tap', env: test_env, depends: [ema_exe, mkwav])

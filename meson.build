project('ema', 'c', version: '0.1.0', license: 'MIT', meson_version: '>=1.0',
  default_options: ['c_std=c11', 'warning_level=3', 'buildtype=debugoptimized', 'b_ndebug=if-release'])

cc = meson.get_compiler('c')
fs = import('fs')
add_project_arguments('-D_POSIX_C_SOURCE=200809L', '-D_DEFAULT_SOURCE', language: 'c')
add_project_arguments(cc.get_supported_arguments(['-Wno-unused-parameter', '-Wno-format-truncation']), language: 'c')

m_dep       = cc.find_library('m', required: false)
thread_dep  = dependency('threads')
fftw_dep    = dependency('fftw3', version: '>=3.3')
lapacke_dep = dependency('lapacke')
lapack_dep  = dependency('lapack', required: false)
sndfile_dep = dependency('sndfile', version: '>=1.0.28')
jansson_dep = dependency('jansson')
plplot_dep  = dependency('plplot', required: get_option('plots'))

subdir('lib')
subdir('tools')
# A man page per subcommand (section 1), installed with the tool.
install_man(files('docs/man/ema-diagnose.1', 'docs/man/ema-frf.1', 'docs/man/ema-mac.1',
  'docs/man/ema-modes.1', 'docs/man/ema-report.1', 'docs/man/ema-simulate.1',
  'docs/man/ema-synth.1', 'docs/man/ema-tire-fit.1', 'docs/man/ema-tire.1'))
if get_option('tests')
  subdir('tests')
  subdir('bench')
endif

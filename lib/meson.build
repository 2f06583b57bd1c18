# Every library module is one file in src/; a module is built as soon as its file exists.
lib_modules = ['status', 'util', 'json', 'campaign', 'recording', 'hits', 'window', 'frf', 'frf_run', 'frfset',
  'uff', 'uff_write', 'modes', 'lsce', 'lsfd', 'stab', 'plscf', 'wavenumber', 'synth', 'mac', 'tire', 'tire_fd', 'tire_effects', 'tire_fit', 'tire_measured', 'tire_damping', 'tire_damping_write',
  'simulate', 'diagnose', 'plot', 'report', 'report_plot', 'report_page']
lib_sources = []
foreach m : lib_modules
  if fs.exists('src' / m + '.c')
    lib_sources += files('src' / m + '.c')
  endif
endforeach

lib_deps = [m_dep, thread_dep, fftw_dep, lapacke_dep, lapack_dep, sndfile_dep, jansson_dep]
lib_c_args = ['-DEMA_VERSION_STRING="' + meson.project_version() + '"']
if plplot_dep.found()
  lib_deps += plplot_dep
  lib_c_args += '-DEMA_HAVE_PLPLOT=1'
endif

ema_inc = include_directories('include')
ema_libs = both_libraries('ema', lib_sources,
  include_directories: [ema_inc, include_directories('src')],
  dependencies: lib_deps, c_args: lib_c_args,
  gnu_symbol_visibility: 'hidden', version: meson.project_version(), install: true)
ema_lib = ema_libs.get_shared_lib()
# The tool and the tests link the static archive: one binary, and tests reach private helpers.
ema_dep = declare_dependency(link_with: ema_libs.get_static_lib(),
  include_directories: ema_inc, dependencies: lib_deps)
ema_private_dep = declare_dependency(link_with: ema_libs.get_static_lib(),
  include_directories: [ema_inc, include_directories('src')], dependencies: lib_deps,
  compile_args: lib_c_args)
install_subdir('include/ema', install_dir: get_option('includedir'))
install_headers('include/ema.h')
pkg = import('pkgconfig')
pkg.generate(ema_lib, description: 'Experimental modal analysis toolkit with an in-plane tire model')

# Every library module is one file in src/. The list is the library: a missing file is a build
# error, not a silently missing feature.
lib_sources = files(
  'src/status.c', 'src/util.c', 'src/json.c',
  'src/campaign.c', 'src/recording.c', 'src/hits.c', 'src/window.c', 'src/frf.c', 'src/frf_run.c',
  'src/frfset.c',
  'src/uff.c', 'src/uff_write.c',
  'src/modes.c', 'src/lsce.c', 'src/lsfd.c', 'src/stab.c', 'src/plscf.c', 'src/wavenumber.c',
  'src/synth.c', 'src/mac.c', 'src/screen.c', 'src/uncertainty.c', 'src/identify.c',
  # the tire model: parameters (tire.c), then its solvers (tire_effects.c, tire_fd.c)
  'src/tire.c', 'src/tire_effects.c', 'src/tire_fd.c', 'src/tire_fit.c', 'src/tire_measured.c',
  'src/tire_damping.c', 'src/tire_damping_write.c',
  'src/simulate.c', 'src/diagnose.c',
  'src/plot.c', 'src/report.c', 'src/report_plot.c', 'src/report_page.c')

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

# One file per subcommand, every one listed: a missing file is a build error.
tool_cmds = ['frf', 'modes', 'synth', 'mac', 'tire', 'tire_fit', 'simulate', 'diagnose', 'report']
tool_sources = files('ema.c', 'cli.c')
tool_args = []
foreach c : tool_cmds
  tool_sources += files('cmd_' + c + '.c')
  tool_args += '-DEMA_HAVE_CMD_' + c.to_upper() + '=1'
endforeach
ema_exe = executable('ema', tool_sources, c_args: tool_args + lib_c_args,
  dependencies: [ema_dep], install: true)

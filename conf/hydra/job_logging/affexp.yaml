# affexp's job logging (selected in config.yaml). What the job prints - the result tables,
# the summary, progress lines, errors - also goes to <output dir>/affexp.log, with times.
# On the console: results on stdout, progress and errors on stderr, as plain lines.
version: 1
formatters:
  plain:
    format: '%(message)s'
  stamped:
    format: '[%(asctime)s][%(name)s][%(levelname)s] %(message)s'
handlers:
  console:
    class: logging.StreamHandler
    formatter: plain
    stream: ext://sys.stderr
  stdout:
    class: logging.StreamHandler
    formatter: plain
    stream: ext://sys.stdout
  file:
    class: logging.FileHandler
    formatter: stamped
    filename: ${hydra.runtime.output_dir}/${hydra.job.name}.log
root:
  level: WARNING
  handlers: [console, file]
loggers:
  affexp:
    level: INFO
  affexp.out:        # affexp.output.emit: the tables and summary, on stdout
    level: INFO
    handlers: [stdout, file]
    propagate: false
disable_existing_loggers: false

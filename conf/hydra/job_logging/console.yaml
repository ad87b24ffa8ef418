# Hydra's default job logging without its file handler: Hydra would open <run dir>/train.log
# before the trainer has checked the start, appending to the log of a run it then refuses.
# The app opens train.log itself once the start is accepted (macmarl.train.HydraRunFiles).
version: 1
formatters:
  simple:
    format: '[%(asctime)s][%(name)s][%(levelname)s] - %(message)s'
handlers:
  console:
    class: logging.StreamHandler
    formatter: simple
    stream: ext://sys.stdout
root:
  level: INFO
  handlers: [console]
disable_existing_loggers: false

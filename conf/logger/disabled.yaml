# @package logger
wandb_mode: disabled

# @package logger
wandb_mode: offline

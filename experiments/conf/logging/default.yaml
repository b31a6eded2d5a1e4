# @package logging
# Run-directory outputs; every key and its default: experiments/schema.py, LoggingSchema.

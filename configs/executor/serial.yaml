backend: serial

map: {size: [100, 100]}
name: café

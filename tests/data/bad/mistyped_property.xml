<scene version="3.0.0">
    <sensor type="perspective">
        <string name="fov" value="45"/>
    </sensor>
</scene>
